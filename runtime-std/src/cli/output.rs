//! JSON and NPZ files written by the subcommands.

use std::path::Path;

use liftfeat::{Features, Matches, DESCRIPTOR_DIM, NORMAL_CHANNELS};
use serde::Serialize;

use super::match_fundamental::FundamentalReport;
use super::match_homography::HomographyReport;
use super::npz::{npy, zip_store};
use super::CliError;

/// Columns of the keypoint array: x, y.
const XY: usize = 2;

/// One image's features, as JSON.
#[derive(Serialize)]
pub struct FeaturesJson {
    width: usize,
    height: usize,
    /// `[x, y, score]` per keypoint.
    keypoints: Vec<[f32; 3]>,
    /// 64 values per keypoint.
    descriptors: Vec<Vec<f32>>,
    /// `[nx, ny, nz]` per keypoint.
    normals: Vec<[f32; 3]>,
}

impl FeaturesJson {
    /// Copies `f`; `with_descriptors` = false leaves the descriptor list empty.
    pub fn new(f: &Features, with_descriptors: bool) -> Self {
        let size = f.image_size();
        Self {
            width: size.width,
            height: size.height,
            keypoints: f.keypoints().iter().map(|k| [k.x, k.y, k.score]).collect(),
            descriptors: if with_descriptors {
                f.descriptors()
                    .chunks_exact(DESCRIPTOR_DIM)
                    .map(<[f32]>::to_vec)
                    .collect()
            } else {
                Vec::new()
            },
            normals: f
                .normals()
                .chunks_exact(NORMAL_CHANNELS)
                .map(|n| [n[0], n[1], n[2]])
                .collect(),
        }
    }
}

/// The result of `liftfeat match`, as JSON.
#[derive(Serialize)]
pub struct MatchReport {
    a: FeaturesJson,
    b: FeaturesJson,
    /// `[i, j, similarity]` per match.
    matches: Vec<(u32, u32, f32)>,
    /// The homography of `--homography`, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    homography: Option<HomographyReport>,
    /// The fundamental matrix of `--fundamental`, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    fundamental: Option<FundamentalReport>,
}

impl MatchReport {
    /// Keypoints (without descriptors) of both images and their matches.
    pub fn new(a: &Features, b: &Features, m: &Matches) -> Self {
        Self {
            a: FeaturesJson::new(a, false),
            b: FeaturesJson::new(b, false),
            matches: m
                .as_slice()
                .iter()
                .map(|m| (m.i, m.j, m.similarity))
                .collect(),
            homography: None,
            fundamental: None,
        }
    }

    /// The same report with the homography of `--homography`.
    pub fn with_homography(mut self, homography: Option<HomographyReport>) -> Self {
        self.homography = homography;
        self
    }

    /// The same report with the fundamental matrix of `--fundamental`.
    pub fn with_fundamental(mut self, fundamental: Option<FundamentalReport>) -> Self {
        self.fundamental = fundamental;
        self
    }
}

/// Writes `bytes` to `path` whole or not at all: into a temporary file
/// beside it, renamed over `path` once complete, so an interrupted run or a
/// full disk never leaves a truncated output under the final name.
pub fn write(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    let failed = |e: std::io::Error| CliError::Write {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    // A device, pipe or link (`/dev/stdout`) is written in place: renaming
    // over it would replace it.
    let special = std::fs::symlink_metadata(path).is_ok_and(|m| !m.file_type().is_file());
    if special {
        return std::fs::write(path, bytes).map_err(failed);
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let partial = path.with_file_name(format!(".{name}.{}.partial", std::process::id()));
    let written = std::fs::write(&partial, bytes).and_then(|()| std::fs::rename(&partial, path));
    if let Err(e) = written {
        // Best effort: the error that matters is the write's.
        let _ = std::fs::remove_file(&partial);
        return Err(failed(e));
    }
    Ok(())
}

/// Writes `value` as pretty JSON.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), CliError> {
    let text = serde_json::to_vec_pretty(value).map_err(|e| CliError::Write {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    write(path, &text)
}

/// Writes `keypoints` (N x 2), `scores` (N), `descriptors` (N x 64, f32),
/// `descriptors_i8` (N x 64, int8) and `normals` (N x 3) as an `.npz`.
pub fn write_npz(path: &Path, f: &Features) -> Result<(), CliError> {
    let n = f.len();
    let xy: Vec<f32> = f.keypoints().iter().flat_map(|k| [k.x, k.y]).collect();
    let scores: Vec<f32> = f.keypoints().iter().map(|k| k.score).collect();
    let entries = [
        ("keypoints.npy".to_string(), npy(&xy, &[n, XY])),
        ("scores.npy".to_string(), npy(&scores, &[n])),
        (
            "descriptors.npy".to_string(),
            npy(f.descriptors(), &[n, DESCRIPTOR_DIM]),
        ),
        (
            "descriptors_i8.npy".to_string(),
            npy(f.descriptors_i8(), &[n, DESCRIPTOR_DIM]),
        ),
        (
            "normals.npy".to_string(),
            npy(f.normals(), &[n, NORMAL_CHANNELS]),
        ),
    ];
    write(path, &zip_store(&entries))
}
