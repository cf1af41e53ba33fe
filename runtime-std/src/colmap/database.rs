//! The writer of a COLMAP database: cameras (each with its rig), images
//! (each with its frame), keypoints, descriptors, matches and two-view
//! geometries, all in one transaction that [`Database::commit`] ends; a
//! writer dropped before that (an error, an interrupted run) leaves the file
//! as it was.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use rusqlite::{params, Connection, OptionalExtension};

use super::camera::Camera;
use super::pairs::{pair_id, MAX_IMAGE_ID};
use super::schema::{CREATE_TABLES, IMAGE_ID_LIMIT, SENSOR_TYPE_CAMERA};
use super::{COLMAP_PIXEL_OFFSET, DESCRIPTOR_BYTE_OFFSET};
use crate::error::{Error, Result};
use crate::features::Features;
use crate::geometry::Mat3;
use crate::matcher::Match;
use liftfeat_core::DESCRIPTOR_DIM;

/// Columns of a keypoint row: x, y (COLMAP also reads 4 and 6, with shape).
const KEYPOINT_COLS: i64 = 2;
/// Columns of a match row: the keypoint indices in the two images.
const MATCH_COLS: i64 = 2;
/// COLMAP's `FeatureExtractorType::UNDEFINED`: the descriptors are not SIFT.
const DESCRIPTOR_TYPE_UNDEFINED: i64 = -1;
/// `TwoViewGeometry::DEGENERATE`: the pair was verified, without a model.
const CONFIG_DEGENERATE: i64 = 1;
/// `TwoViewGeometry::UNCALIBRATED`: a fundamental matrix and its inliers.
const CONFIG_UNCALIBRATED: i64 = 3;

/// A camera of the database.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct CameraId(pub u32);

/// An image of the database.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ImageId(pub u32);

/// The verified geometry of an image pair.
#[derive(Clone, Debug, PartialEq)]
pub struct TwoViewGeometry {
    /// `[x_b, y_b, 1] f [x_a, y_a, 1]^T = 0` in COLMAP's pixel convention,
    /// for the pair `(a, b)` as given to [`Database::add_two_view_geometry`];
    /// `None`: verified, no model found (COLMAP's "degenerate").
    pub f: Option<Mat3>,
    /// The matches consistent with `f`.
    pub inliers: Vec<Match>,
}

/// A COLMAP database open for writing, inside one transaction.
pub struct Database {
    conn: Connection,
    path: PathBuf,
    /// The rig of each camera added.
    rigs: HashMap<CameraId, i64>,
}

impl Database {
    /// Opens (or creates) the database at `path`, creates the tables that
    /// are missing and starts the transaction.
    ///
    /// # Errors
    /// [`Error::Database`] if the file cannot be opened, is not an SQLite
    /// database, or is locked by another writer.
    pub fn open(path: &Path) -> Result<Self> {
        let fail = |e: rusqlite::Error| database_error(path, e);
        let conn = Connection::open(path).map_err(fail)?;
        conn.execute_batch("BEGIN IMMEDIATE;").map_err(fail)?;
        conn.execute_batch(CREATE_TABLES).map_err(fail)?;
        Ok(Self {
            conn,
            path: path.to_path_buf(),
            rigs: HashMap::new(),
        })
    }

    /// The error of a failed statement, naming the database.
    fn fail(&self, e: rusqlite::Error) -> Error {
        database_error(&self.path, e)
    }

    /// Those of `names` that are already images of the database.
    ///
    /// # Errors
    /// [`Error::Database`] if the query fails.
    pub fn existing_images(&self, names: &[String]) -> Result<Vec<String>> {
        let mut out = Vec::new();
        for name in names {
            if self.image_by_name(name)?.is_some() {
                out.push(name.clone());
            }
        }
        Ok(out)
    }

    /// The id and camera of the image named `name`.
    fn image_by_name(&self, name: &str) -> Result<Option<(i64, i64)>> {
        self.conn
            .query_row(
                "SELECT image_id, camera_id FROM images WHERE name = ?1",
                [name],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .optional()
            .map_err(|e| self.fail(e))
    }

    /// Deletes the images named `names` and all that refers to them: their
    /// keypoints, descriptors and frames, the matches and two-view
    /// geometries of their pairs, and their cameras (with the cameras'
    /// rigs) when no other image uses them. Returns how many were deleted.
    ///
    /// # Errors
    /// [`Error::Database`] if a statement fails.
    pub fn remove_images(&mut self, names: &[String]) -> Result<usize> {
        let factor = MAX_IMAGE_ID as i64;
        let mut removed = 0;
        for name in names {
            let Some((id, camera)) = self.image_by_name(name)? else {
                continue;
            };
            let frames = "SELECT frame_id FROM frame_data WHERE data_id = ?1 AND sensor_type = ?2";
            let steps: [(String, Vec<i64>); 7] = [
                ("DELETE FROM keypoints WHERE image_id = ?1".into(), vec![id]),
                (
                    "DELETE FROM descriptors WHERE image_id = ?1".into(),
                    vec![id],
                ),
                (
                    format!("DELETE FROM frames WHERE frame_id IN ({frames})"),
                    vec![id, SENSOR_TYPE_CAMERA],
                ),
                (
                    format!("DELETE FROM frame_data WHERE frame_id IN ({frames})"),
                    vec![id, SENSOR_TYPE_CAMERA],
                ),
                (
                    "DELETE FROM matches WHERE pair_id / ?2 = ?1 OR pair_id % ?2 = ?1".into(),
                    vec![id, factor],
                ),
                (
                    "DELETE FROM two_view_geometries WHERE pair_id / ?2 = ?1 OR pair_id % ?2 = ?1"
                        .into(),
                    vec![id, factor],
                ),
                ("DELETE FROM images WHERE image_id = ?1".into(), vec![id]),
            ];
            self.run_all(&steps)?;
            let still_used: i64 = self
                .conn
                .query_row(
                    "SELECT COUNT(*) FROM images WHERE camera_id = ?1",
                    [camera],
                    |r| r.get(0),
                )
                .map_err(|e| self.fail(e))?;
            if still_used == 0 {
                let rigs =
                    "SELECT rig_id FROM rigs WHERE ref_sensor_id = ?1 AND ref_sensor_type = ?2";
                let steps: [(String, Vec<i64>); 3] = [
                    (
                        format!("DELETE FROM rig_sensors WHERE rig_id IN ({rigs})"),
                        vec![camera, SENSOR_TYPE_CAMERA],
                    ),
                    (
                        "DELETE FROM rigs WHERE ref_sensor_id = ?1 AND ref_sensor_type = ?2".into(),
                        vec![camera, SENSOR_TYPE_CAMERA],
                    ),
                    (
                        "DELETE FROM cameras WHERE camera_id = ?1".into(),
                        vec![camera],
                    ),
                ];
                self.run_all(&steps)?;
            }
            removed += 1;
        }
        Ok(removed)
    }

    /// Runs each statement with its parameters.
    fn run_all(&self, steps: &[(String, Vec<i64>)]) -> Result<()> {
        for (sql, values) in steps {
            self.conn
                .execute(sql, rusqlite::params_from_iter(values))
                .map_err(|e| self.fail(e))?;
        }
        Ok(())
    }

    /// Adds `camera` and its rig (the camera as the rig's only sensor).
    ///
    /// # Errors
    /// [`Error::Database`] if an insert fails.
    pub fn add_camera(&mut self, camera: &Camera) -> Result<CameraId> {
        let params_blob: Vec<u8> = camera.params.iter().flat_map(|p| p.to_le_bytes()).collect();
        self.conn
            .execute(
                "INSERT INTO cameras (model, width, height, params, prior_focal_length) \
                 VALUES (?1, ?2, ?3, ?4, ?5)",
                params![
                    camera.model.id(),
                    camera.width,
                    camera.height,
                    params_blob,
                    i64::from(camera.known_focal)
                ],
            )
            .map_err(|e| self.fail(e))?;
        let id = self.checked_id(self.conn.last_insert_rowid(), "camera")?;
        self.conn
            .execute(
                "INSERT INTO rigs (ref_sensor_id, ref_sensor_type) VALUES (?1, ?2)",
                params![id, SENSOR_TYPE_CAMERA],
            )
            .map_err(|e| self.fail(e))?;
        let camera = CameraId(id);
        self.rigs.insert(camera, self.conn.last_insert_rowid());
        Ok(camera)
    }

    /// Adds the image `name` (its path relative to the image folder) taken
    /// by `camera`, with its frame, keypoints and descriptors.
    ///
    /// # Errors
    /// [`Error::Database`] if `camera` was not added by this writer, the
    /// name is already taken, or an insert fails.
    pub fn add_image(
        &mut self,
        name: &str,
        camera: CameraId,
        features: &Features,
    ) -> Result<ImageId> {
        let rig = *self.rigs.get(&camera).ok_or_else(|| Error::Database {
            path: self.path.clone(),
            reason: format!("camera {} was not added by this run", camera.0),
        })?;
        self.conn
            .execute(
                "INSERT INTO images (name, camera_id) VALUES (?1, ?2)",
                params![name, camera.0],
            )
            .map_err(|e| self.fail(e))?;
        let id = self.checked_id(self.conn.last_insert_rowid(), "image")?;
        self.conn
            .execute("INSERT INTO frames (rig_id) VALUES (?1)", [rig])
            .map_err(|e| self.fail(e))?;
        let frame = self.conn.last_insert_rowid();
        self.conn
            .execute(
                "INSERT INTO frame_data (frame_id, data_id, sensor_id, sensor_type) \
                 VALUES (?1, ?2, ?3, ?4)",
                params![frame, id, camera.0, SENSOR_TYPE_CAMERA],
            )
            .map_err(|e| self.fail(e))?;
        let rows = features.len() as i64;
        let keypoints = keypoint_blob(features);
        self.conn
            .execute(
                "INSERT INTO keypoints (image_id, rows, cols, data) VALUES (?1, ?2, ?3, ?4)",
                params![id, rows, KEYPOINT_COLS, keypoints],
            )
            .map_err(|e| self.fail(e))?;
        self.conn
            .execute(
                "INSERT INTO descriptors (image_id, type, rows, cols, data) \
                 VALUES (?1, ?2, ?3, ?4, ?5)",
                params![
                    id,
                    DESCRIPTOR_TYPE_UNDEFINED,
                    rows,
                    DESCRIPTOR_DIM as i64,
                    descriptor_blob(features)
                ],
            )
            .map_err(|e| self.fail(e))?;
        Ok(ImageId(id))
    }

    /// Adds the matches of images `a` and `b` (`i` indexes `a`'s keypoints,
    /// `j` `b`'s); stored with the smaller id first.
    ///
    /// # Errors
    /// [`Error::Database`] if `a == b` or the insert fails (the pair
    /// already has matches, for one).
    pub fn add_matches(&mut self, a: ImageId, b: ImageId, matches: &[Match]) -> Result<()> {
        let (pair, swapped) = self.pair(a, b)?;
        self.conn
            .execute(
                "INSERT INTO matches (pair_id, rows, cols, data) VALUES (?1, ?2, ?3, ?4)",
                params![
                    pair,
                    matches.len() as i64,
                    MATCH_COLS,
                    match_blob(matches, swapped)
                ],
            )
            .map_err(|e| self.fail(e))?;
        Ok(())
    }

    /// Adds the verified geometry of images `a` and `b`: with a fundamental
    /// matrix, COLMAP's "uncalibrated" configuration and its inliers; without,
    /// "degenerate" and none. Stored with the smaller id first (the matrix
    /// transposed when that swaps the images).
    ///
    /// # Errors
    /// As [`Self::add_matches`].
    pub fn add_two_view_geometry(
        &mut self,
        a: ImageId,
        b: ImageId,
        geometry: &TwoViewGeometry,
    ) -> Result<()> {
        let (pair, swapped) = self.pair(a, b)?;
        let (config, inliers, f) = match &geometry.f {
            Some(f) => {
                let f = if swapped { transpose(f) } else { *f };
                let blob: Vec<u8> = f.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
                (CONFIG_UNCALIBRATED, geometry.inliers.as_slice(), Some(blob))
            }
            None => (CONFIG_DEGENERATE, &[][..], None),
        };
        self.conn
            .execute(
                "INSERT INTO two_view_geometries (pair_id, rows, cols, data, config, F) \
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
                params![
                    pair,
                    inliers.len() as i64,
                    MATCH_COLS,
                    match_blob(inliers, swapped),
                    config,
                    f
                ],
            )
            .map_err(|e| self.fail(e))?;
        Ok(())
    }

    /// Ends the transaction: everything written becomes part of the file.
    ///
    /// # Errors
    /// [`Error::Database`] if the commit fails (the file is then unchanged).
    pub fn commit(self) -> Result<()> {
        self.conn
            .execute_batch("COMMIT;")
            .map_err(|e| database_error(&self.path, e))
    }

    /// The pair id of `a` and `b`, refusing an image paired with itself.
    fn pair(&self, a: ImageId, b: ImageId) -> Result<(i64, bool)> {
        if a == b {
            return Err(Error::Database {
                path: self.path.clone(),
                reason: format!("image {} cannot be paired with itself", a.0),
            });
        }
        let (id, swapped) = pair_id(a, b);
        // Below MAX_IMAGE_ID^2 < i64::MAX.
        Ok((id as i64, swapped))
    }

    /// `id` as a 32-bit id below COLMAP's limit.
    fn checked_id(&self, id: i64, what: &str) -> Result<u32> {
        u32::try_from(id)
            .ok()
            .filter(|_| id < IMAGE_ID_LIMIT)
            .ok_or_else(|| Error::Database {
                path: self.path.clone(),
                reason: format!("{what} id {id} is above COLMAP's limit of {IMAGE_ID_LIMIT}"),
            })
    }
}

/// Keypoints as `float32` rows `x, y` in COLMAP's pixel convention.
fn keypoint_blob(features: &Features) -> Vec<u8> {
    features
        .keypoints()
        .iter()
        .flat_map(|k| [k.x, k.y])
        .flat_map(|v| ((f64::from(v) + COLMAP_PIXEL_OFFSET) as f32).to_le_bytes())
        .collect()
}

/// int8 descriptors as unsigned bytes, offset by [`DESCRIPTOR_BYTE_OFFSET`].
fn descriptor_blob(features: &Features) -> Vec<u8> {
    features
        .descriptors_i8()
        .iter()
        .map(|&d| (i16::from(d) + DESCRIPTOR_BYTE_OFFSET) as u8)
        .collect()
}

/// Matches as `uint32` rows, the columns swapped when the images are.
fn match_blob(matches: &[Match], swapped: bool) -> Vec<u8> {
    matches
        .iter()
        .flat_map(|m| if swapped { [m.j, m.i] } else { [m.i, m.j] })
        .flat_map(u32::to_le_bytes)
        .collect()
}

/// `m` transposed.
fn transpose(m: &Mat3) -> Mat3 {
    let mut t = [[0.0; 3]; 3];
    for (r, row) in m.iter().enumerate() {
        for (c, v) in row.iter().enumerate() {
            t[c][r] = *v;
        }
    }
    t
}

/// An SQLite error as the library's, in words a user can act on.
fn database_error(path: &Path, e: rusqlite::Error) -> Error {
    let reason = match e.sqlite_error_code() {
        Some(rusqlite::ErrorCode::NotADatabase) => {
            "the file is not an SQLite database (or it is damaged)".to_owned()
        }
        Some(rusqlite::ErrorCode::DatabaseBusy | rusqlite::ErrorCode::DatabaseLocked) => {
            "another program is writing to it; try again when it is done".to_owned()
        }
        _ => e.to_string(),
    };
    Error::Database {
        path: path.to_path_buf(),
        reason,
    }
}
