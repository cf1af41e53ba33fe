//! `liftfeat extract DIR|FILES... --out-dir D`: the features of many images,
//! one file per image, on several workers at once. Files that cannot be
//! read or decoded are reported and skipped; the run goes on.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;

use liftfeat::Features;

use super::board_args::available_cores;
use super::eval_cmd::progress;
use super::extractors::Extractors;
use super::image_files::ImageFile;
use super::{keypoint_count, output, CliError, CommonArgs};

/// The file format of `--format`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BatchFormat {
    /// NumPy `.npz`: keypoints, scores, descriptors, descriptors_i8, normals.
    #[default]
    Npz,
    /// JSON: width, height, keypoints `[x, y, score]`, descriptors, normals.
    Json,
}

impl BatchFormat {
    /// The extension appended to the image's name.
    fn extension(self) -> &'static str {
        match self {
            Self::Npz => "npz",
            Self::Json => "json",
        }
    }
}

/// What one batch run is asked to do.
pub struct Batch<'a> {
    /// The images, in the order given.
    pub images: &'a [ImageFile],
    /// The folder the outputs go to.
    pub out_dir: &'a Path,
    /// The format of the outputs.
    pub format: BatchFormat,
    /// `--jobs`, when given.
    pub jobs: Option<usize>,
}

/// The result of one image, sent from a worker.
enum Outcome {
    /// Written to the path, with the printed summary.
    Done(String),
    /// The image was skipped for the reason.
    Skipped(String),
}

/// `out_dir/NAME.EXT`: the image's name with the format's extension
/// appended, so `a.png` and `a.jpg` never share an output.
pub fn output_path(out_dir: &Path, name: &str, format: BatchFormat) -> PathBuf {
    out_dir.join(format!("{name}.{}", format.extension()))
}

/// Workers that run at once: `--jobs` (clamped to the cores, with a note),
/// else as many as the cores allow at `threads` network threads each; never
/// more than the images.
fn workers(jobs: Option<usize>, threads: usize, images: usize) -> usize {
    let cores = available_cores();
    let n = match jobs {
        Some(j) if j > cores => {
            eprintln!("note: --jobs {j} is more than the {cores} cores available; using {cores}");
            cores
        }
        Some(j) => j,
        None => (cores / threads.max(1)).max(1),
    };
    n.clamp(1, images.max(1))
}

/// Runs the batch: every image is extracted and written, or skipped with
/// its reason on stderr.
///
/// # Errors
/// [`CliError::Write`] when an output cannot be written (the run stops:
/// that is no fault of the image), [`CliError::Usage`] when every image
/// was skipped, and the model's errors.
pub fn run(common: &CommonArgs, batch: &Batch<'_>) -> Result<(), CliError> {
    std::fs::create_dir_all(batch.out_dir).map_err(|e| CliError::Write {
        path: batch.out_dir.to_path_buf(),
        reason: e.to_string(),
    })?;
    let bytes = common.model_bytes()?;
    let n = batch.images.len();
    let workers = workers(batch.jobs, common.threads(), n);
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let bar = progress(n, "images");
    let (tx, rx) = mpsc::channel::<(usize, Result<Outcome, CliError>)>();
    let mut skipped: Vec<(usize, String)> = Vec::new();
    let mut written = 0usize;
    let mut fatal: Option<CliError> = None;
    std::thread::scope(|scope| {
        for _ in 0..workers {
            let tx = tx.clone();
            let (next, stop, bytes) = (&next, &stop, &bytes[..]);
            scope.spawn(move || {
                let mut extractors = Extractors::new(common, bytes, common.max_side());
                let mut features = Features::new();
                while !stop.load(Ordering::Relaxed) {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(image) = batch.images.get(i) else {
                        break;
                    };
                    let outcome = one(common, batch, image, &mut extractors, &mut features);
                    if tx.send((i, outcome)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for (i, outcome) in rx {
            bar.inc(1);
            match outcome {
                Ok(Outcome::Done(line)) => {
                    written += 1;
                    bar.suspend(|| println!("{line}"));
                }
                Ok(Outcome::Skipped(reason)) => {
                    bar.suspend(|| {
                        eprintln!("skipping {}: {reason}", batch.images[i].path.display());
                    });
                    skipped.push((i, reason));
                }
                Err(e) => {
                    stop.store(true, Ordering::Relaxed);
                    fatal.get_or_insert(e);
                }
            }
        }
    });
    bar.finish_and_clear();
    if let Some(e) = fatal {
        return Err(e);
    }
    println!(
        "wrote the features of {written} of {n} images to {}",
        batch.out_dir.display()
    );
    if skipped.is_empty() {
        return Ok(());
    }
    skipped.sort();
    let names: Vec<&str> = skipped
        .iter()
        .map(|(i, _)| batch.images[*i].name.as_str())
        .collect();
    println!("{} image(s) skipped: {}", skipped.len(), names.join(", "));
    if written == 0 {
        return Err(CliError::Usage(format!(
            "none of the {n} images could be extracted"
        )));
    }
    Ok(())
}

/// Extracts and writes one image; a bad image is an [`Outcome::Skipped`],
/// a failed write an error.
fn one(
    common: &CommonArgs,
    batch: &Batch<'_>,
    image: &ImageFile,
    extractors: &mut Extractors<'_>,
    features: &mut Features,
) -> Result<Outcome, CliError> {
    let img = match common.open(&image.path) {
        Ok(img) => img,
        Err(e) => return Ok(Outcome::Skipped(e.to_string())),
    };
    if let Err(e) = extractors.extract(&img, features) {
        return match e {
            CliError::Lib(_) | CliError::Usage(_) => Ok(Outcome::Skipped(e.to_string())),
            other => Err(other),
        };
    }
    let path = output_path(batch.out_dir, &image.name, batch.format);
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(|e| CliError::Write {
            path: parent.to_path_buf(),
            reason: e.to_string(),
        })?;
    }
    match batch.format {
        BatchFormat::Npz => output::write_npz(&path, features)?,
        BatchFormat::Json => output::write_json(&path, &output::FeaturesJson::new(features, true))?,
    }
    Ok(Outcome::Done(format!(
        "{}: {}",
        image.name,
        keypoint_count(features)
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_keep_the_image_name_and_add_the_extension() {
        let d = Path::new("out");
        assert_eq!(
            output_path(d, "sub/a.png", BatchFormat::Npz),
            Path::new("out/sub/a.png.npz")
        );
        assert_eq!(
            output_path(d, "a.jpg", BatchFormat::Json),
            Path::new("out/a.jpg.json")
        );
    }

    #[test]
    fn workers_never_outnumber_the_images_or_the_cores() {
        let cores = available_cores();
        assert_eq!(workers(None, 1, 1), 1);
        assert_eq!(workers(None, 1, 100), cores);
        assert_eq!(workers(Some(cores + 3), 1, 100), cores);
        assert_eq!(workers(Some(1), 1, 100), 1);
        assert_eq!(workers(None, cores, 100), 1);
    }
}
