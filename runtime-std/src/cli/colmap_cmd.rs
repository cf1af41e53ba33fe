//! `liftfeat colmap DIR --database DB`: the features of a folder of images,
//! their matches and fundamental-matrix inliers, written into a COLMAP
//! database for COLMAP's mappers.

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use liftfeat::colmap::COLMAP_PIXEL_OFFSET;
use liftfeat::colmap::{Camera, CameraId, Database, ImageId, PairSelection, TwoViewGeometry};
use liftfeat::geometry::{self, Intrinsics, RobustConfig};
use liftfeat::{Error, Features, Match};

use super::eval_cmd::progress;
use super::extractors::Extractors;
use super::match_fundamental::FUNDAMENTAL_THRESHOLD_PX;
use super::{matcher, paths, trust, vo_cmd, CliError, CommonArgs};

/// Fewest matches the fundamental matrix is estimated from (the 8-point
/// algorithm's minimal sample).
const MIN_MATCHES_FOR_F: usize = 8;
/// Image names listed in the refusal to overwrite.
const NAMES_SHOWN: usize = 3;

/// Arguments of `liftfeat colmap`.
#[derive(Args, Debug)]
pub struct ColmapArgs {
    /// Folder of images (PNG, JPEG or PNM; not its subfolders), in name
    /// order; their file names become the images' names. An image that
    /// cannot be read or decoded is skipped with a note on stderr, and
    /// counted in the summary.
    dir: PathBuf,
    /// The COLMAP database to write (created if missing; the tables COLMAP
    /// needs are added to an existing one). Everything is written in one
    /// transaction: a failed or interrupted run leaves the file unchanged.
    #[arg(long, value_name = "DB")]
    database: PathBuf,
    /// Pairs to match: `exhaustive` (every pair), `sequential:N` (each image
    /// with the next N in name order), or a file of `name1 name2` lines
    /// (names relative to DIR, as COLMAP's and hloc's pair lists).
    #[arg(long, value_name = "exhaustive|sequential:N|FILE", default_value = "exhaustive", value_parser = parse_pairs)]
    pairs: PairSelection,
    /// One camera per image, or one for all (`single`: images of another
    /// size than the first are skipped). Unknown cameras get COLMAP's
    /// guess: simple radial, focal length 1.2 times the longer side.
    #[arg(long, value_enum, default_value_t)]
    camera: CameraArg,
    /// Known pinhole intrinsics `fx,fy,cx,cy` in pixels, with integer pixel
    /// coordinates at pixel centres (OpenCV's convention, as `vo` takes
    /// them): one camera for all images, of the first image's size.
    #[arg(long, value_name = "FX,FY,CX,CY", value_parser = vo_cmd::parse_intrinsics)]
    intrinsics: Option<[f64; 4]>,
    /// Replace the images of the database that have the names of this
    /// run's: they are deleted first with their keypoints, descriptors,
    /// matches and two-view geometries (and their cameras if no other image
    /// uses them); other images are kept. Without it, such a database is
    /// refused.
    #[arg(long)]
    overwrite: bool,
    /// Match the int8 descriptors (exact integer dot products) instead of
    /// the f32 ones. The network's weights are `--precision`.
    #[arg(long = "int8-descriptors")]
    int8: bool,
    /// Inlier threshold of the fundamental matrix (Sampson distance), pixels.
    #[arg(long, value_name = "PX", default_value_t = FUNDAMENTAL_THRESHOLD_PX, value_parser = super::parse_pixels)]
    epipolar_px: f64,
    #[command(flatten)]
    pub(super) common: CommonArgs,
}

/// `--camera`.
#[derive(ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
enum CameraArg {
    /// A camera per image.
    #[default]
    PerImage,
    /// One camera shared by all images.
    Single,
}

/// `--pairs`.
fn parse_pairs(s: &str) -> Result<PairSelection, String> {
    s.parse()
}

/// An image written into the database.
struct Written {
    id: ImageId,
    features: Features,
}

/// What a run wrote, for the summary.
#[derive(Default)]
struct Totals {
    cameras: usize,
    pairs: usize,
    verified: usize,
    matches: usize,
    inliers: usize,
}

/// Runs `liftfeat colmap`; a database file this run created is removed
/// again when the run fails.
pub fn run(args: &ColmapArgs) -> Result<(), CliError> {
    paths::check_output("--database", &args.database)?;
    let fresh = !args.database.exists();
    let result = write(args);
    if result.is_err() && fresh {
        // Only the empty file of a rolled-back transaction is left there.
        let _ = std::fs::remove_file(&args.database);
    }
    result
}

/// Extracts, matches, verifies and writes the database.
fn write(args: &ColmapArgs) -> Result<(), CliError> {
    let c = &args.common;
    let files = paths::image_files(&args.dir)?;
    let names = image_names(&args.dir, &files)?;
    if names.len() < 2 {
        return Err(CliError::Usage(format!(
            "{} has {} image(s) ({}): COLMAP needs at least 2",
            args.dir.display(),
            names.len(),
            paths::IMAGE_EXTENSIONS.join(", ")
        )));
    }
    let pairs = args.pairs.pairs(&names)?;
    let mut db = Database::open(&args.database)?;
    let existing = db.existing_images(&names)?;
    if !existing.is_empty() {
        if !args.overwrite {
            return Err(overwrite_refusal(&args.database, &existing));
        }
        db.remove_images(&existing)?;
    }
    let bytes = c.model_bytes()?;
    let mut extractors = Extractors::new(c, &bytes, c.max_side());
    let mut totals = Totals::default();
    let mut shared: Option<(CameraId, usize, usize)> = None;
    let mut written: Vec<Option<Written>> = Vec::with_capacity(files.len());
    let mut skipped = 0;
    let bar = progress(files.len(), "images");
    for (path, name) in files.iter().zip(&names) {
        bar.inc(1);
        let mut skip = |reason: String| {
            bar.suspend(|| eprintln!("skipping image {}: {reason}", path.display()));
            skipped += 1;
        };
        let img = match c.open(path) {
            Ok(img) => img,
            Err(e) => {
                skip(e.to_string());
                written.push(None);
                continue;
            }
        };
        let (w, h) = (img.width(), img.height());
        let one_camera = args.camera == CameraArg::Single || args.intrinsics.is_some();
        let camera = match shared {
            Some((id, sw, sh)) if one_camera => {
                if (w, h) != (sw, sh) {
                    skip(format!(
                        "it is {w}x{h}, the shared camera {sw}x{sh} (--camera single or \
                         --intrinsics): all images must have one size"
                    ));
                    written.push(None);
                    continue;
                }
                id
            }
            _ => {
                let id = db.add_camera(&camera_for(args.intrinsics, w, h)?)?;
                totals.cameras += 1;
                if one_camera {
                    shared = Some((id, w, h));
                }
                id
            }
        };
        let mut features = Features::new();
        extractors.extract(&img, &mut features)?;
        let id = db.add_image(name, camera, &features)?;
        written.push(Some(Written { id, features }));
    }
    bar.finish_and_clear();
    let good = written.iter().flatten().count();
    if good < 2 {
        return Err(CliError::Usage(format!(
            "COLMAP needs at least 2 images; {skipped} of {} in {} were skipped",
            files.len(),
            args.dir.display()
        )));
    }
    let usable: Vec<(&Written, &Written)> = pairs
        .iter()
        .filter_map(|&(i, j)| Some((written[i].as_ref()?, written[j].as_ref()?)))
        .collect();
    let mut m = matcher(args.int8, c.threads())?;
    let robust = RobustConfig::homography().with_threshold_px(args.epipolar_px);
    let bar = progress(usable.len(), "pairs");
    for (a, b) in usable {
        bar.inc(1);
        let matches = m.match_features(&a.features, &b.features)?;
        db.add_matches(a.id, b.id, matches.as_slice())?;
        let geometry = verify(&a.features, &b.features, matches.as_slice(), &robust);
        totals.pairs += 1;
        totals.matches += matches.len();
        if geometry.f.is_some() {
            totals.verified += 1;
            totals.inliers += geometry.inliers.len();
        }
        db.add_two_view_geometry(a.id, b.id, &geometry)?;
    }
    bar.finish_and_clear();
    db.commit()?;
    let mean = |n: usize, of: usize| if of == 0 { 0.0 } else { n as f64 / of as f64 };
    println!(
        "COLMAP database {}: {good} images, {} camera(s), {} pairs matched (mean {:.0} \
         matches), {} verified by a fundamental matrix (mean {:.0} inliers)",
        args.database.display(),
        totals.cameras,
        totals.pairs,
        mean(totals.matches, totals.pairs),
        totals.verified,
        mean(totals.inliers, totals.verified),
    );
    if !existing.is_empty() {
        println!("{} image(s) replaced (--overwrite)", existing.len());
    }
    if skipped > 0 {
        println!("{skipped} image(s) skipped (see the notes above)");
    }
    Ok(())
}

/// The names of `files` relative to `dir` (their file names).
fn image_names(dir: &Path, files: &[PathBuf]) -> Result<Vec<String>, CliError> {
    files
        .iter()
        .map(|f| {
            f.file_name()
                .and_then(|n| n.to_str())
                .map(str::to_owned)
                .ok_or_else(|| {
                    Error::EvalData {
                        path: dir.to_path_buf(),
                        reason: format!(
                            "{}: a COLMAP image name must be valid UTF-8; rename the file",
                            f.display()
                        ),
                    }
                    .into()
                })
        })
        .collect()
}

/// The refusal to write over images of the same names.
fn overwrite_refusal(database: &Path, existing: &[String]) -> CliError {
    let shown: Vec<&str> = existing
        .iter()
        .take(NAMES_SHOWN)
        .map(String::as_str)
        .collect();
    let more = existing.len().saturating_sub(NAMES_SHOWN);
    CliError::Usage(format!(
        "--database {} already has {} of these images ({}{}): pass --overwrite to replace \
         them, or give another database",
        database.display(),
        existing.len(),
        shown.join(", "),
        if more > 0 {
            format!(" and {more} more")
        } else {
            String::new()
        }
    ))
}

/// The camera of a `w x h` image: known intrinsics or COLMAP's guess.
fn camera_for(intrinsics: Option<[f64; 4]>, w: usize, h: usize) -> Result<Camera, CliError> {
    let side = |v: usize| {
        u32::try_from(v)
            .map_err(|_| CliError::Usage(format!("an image side of {v} px is too large")))
    };
    let (w, h) = (side(w)?, side(h)?);
    Ok(match intrinsics {
        Some([fx, fy, cx, cy]) => Camera::pinhole(w, h, &Intrinsics::new(fx, fy, cx, cy)),
        None => Camera::default_for(w, h),
    })
}

/// The fundamental matrix of a pair's matches, in COLMAP's pixel
/// convention, with its inliers; none (a degenerate pair) below
/// [`trust::MIN_TRUSTED_INLIERS`] inliers.
fn verify(
    fa: &Features,
    fb: &Features,
    matches: &[Match],
    robust: &RobustConfig,
) -> TwoViewGeometry {
    let none = TwoViewGeometry {
        f: None,
        inliers: Vec::new(),
    };
    if matches.len() < MIN_MATCHES_FOR_F {
        return none;
    }
    let shift = |p: &liftfeat::Keypoint| {
        [
            f64::from(p.x) + COLMAP_PIXEL_OFFSET,
            f64::from(p.y) + COLMAP_PIXEL_OFFSET,
        ]
    };
    let (ka, kb) = (fa.keypoints(), fb.keypoints());
    let p0: Vec<_> = matches.iter().map(|m| shift(&ka[m.i as usize])).collect();
    let p1: Vec<_> = matches.iter().map(|m| shift(&kb[m.j as usize])).collect();
    let Ok(est) = geometry::estimate_fundamental(&p0, &p1, robust) else {
        return none;
    };
    let inliers: Vec<Match> = matches
        .iter()
        .zip(&est.inliers)
        .filter(|(_, &inlier)| inlier)
        .map(|(m, _)| *m)
        .collect();
    if inliers.len() < trust::MIN_TRUSTED_INLIERS {
        return none;
    }
    TwoViewGeometry {
        f: Some(est.f),
        inliers,
    }
}
