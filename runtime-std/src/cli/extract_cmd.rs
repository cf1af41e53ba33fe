//! `liftfeat extract IMG`: features of one image as JSON or NPZ; with
//! `--out-dir`, of many images and folders (`extract_batch`).

use std::path::{Path, PathBuf};

use clap::Args;

use super::activity::Activity;
use super::extract_batch::{self, Batch, BatchFormat};
use super::{image_files, keypoint_count, ms, output, paths, CliError, CommonArgs};

/// Arguments of `liftfeat extract`.
#[derive(Args, Debug)]
pub struct ExtractArgs {
    /// The image (PNG, JPEG or PNM); with `--out-dir`, any number of images
    /// and folders (searched with their subfolders).
    #[arg(value_name = "IMAGE", required = true)]
    inputs: Vec<PathBuf>,
    /// Write keypoints, descriptors and normals as JSON.
    #[arg(long, value_name = "JSON", conflicts_with = "npz")]
    json: Option<PathBuf>,
    /// Write them as a NumPy `.npz` (keypoints, scores, descriptors,
    /// descriptors_i8, normals).
    #[arg(long, value_name = "NPZ")]
    npz: Option<PathBuf>,
    /// Write one file per image into this folder, named after the image
    /// with the format's extension added (`sub/a.png` gives
    /// `D/sub/a.png.npz`); unreadable images are reported and skipped.
    #[arg(long, value_name = "D", conflicts_with_all = ["json", "npz"])]
    out_dir: Option<PathBuf>,
    /// The format of the `--out-dir` files.
    #[arg(long, value_enum, default_value_t = BatchFormat::Npz, requires = "out_dir")]
    format: BatchFormat,
    /// Images extracted at once with `--out-dir`, each worker with its own
    /// model [default: the cores divided by --threads].
    #[arg(long, value_name = "N", requires = "out_dir", value_parser = clap::value_parser!(u32).range(1..))]
    jobs: Option<u32>,
    #[command(flatten)]
    pub(super) common: CommonArgs,
}

/// Runs `liftfeat extract`.
pub fn run(args: &ExtractArgs) -> Result<(), CliError> {
    if let Some(out_dir) = &args.out_dir {
        let images = image_files::collect(&args.inputs)?;
        return extract_batch::run(
            &args.common,
            &Batch {
                images: &images,
                out_dir,
                format: args.format,
                jobs: args.jobs.map(|j| j as usize),
            },
        );
    }
    let image = single_input(&args.inputs)?;
    one(args, image)
}

/// The one image of a run without `--out-dir`.
///
/// # Errors
/// [`CliError::Usage`] for several inputs or a folder: those need `--out-dir`.
fn single_input(inputs: &[PathBuf]) -> Result<&Path, CliError> {
    match inputs {
        [one] if !one.is_dir() => Ok(one),
        [one] => Err(CliError::Usage(format!(
            "{} is a folder: give --out-dir D to write one file per image",
            one.display()
        ))),
        _ => Err(CliError::Usage(format!(
            "{} inputs: give --out-dir D to write one file per image",
            inputs.len()
        ))),
    }
}

/// Extracts one image and prints (and writes) its features.
fn one(args: &ExtractArgs, image: &Path) -> Result<(), CliError> {
    let c = &args.common;
    paths::check_outputs(&[
        ("--json", args.json.as_deref()),
        ("--npz", args.npz.as_deref()),
    ])?;
    let activity = Activity::start();
    activity.say(format!("reading {}", image.display()));
    let img = c.open(image)?;
    let bytes = c.model_bytes()?;
    activity.say("loading the model");
    let mut ex = c.extractor(&bytes, img.width(), img.height())?;
    let mut f = liftfeat::Features::new();
    activity.say(format!("extracting {}", image.display()));
    let t = ex.extract_into(&img.view(), &mut f)?;
    drop(activity);
    let run_at = c.run_size(img.width(), img.height(), c.max_side())?;
    let scaled = if run_at == (img.width(), img.height()) {
        String::new()
    } else {
        format!(
            " (run at {}x{}, reported in original pixels)",
            run_at.0, run_at.1
        )
    };
    println!(
        "{}: {}{scaled} | preprocess {:.1} ms, network {:.1} ms, decode {:.1} ms, sampling {:.1} ms",
        image.display(),
        keypoint_count(&f),
        ms(t.preprocess),
        ms(t.network),
        ms(t.decode),
        ms(t.sampling)
    );
    if let Some(path) = &args.json {
        output::write_json(path, &output::FeaturesJson::new(&f, true))?;
    }
    if let Some(path) = &args.npz {
        output::write_npz(path, &f)?;
    }
    Ok(())
}
