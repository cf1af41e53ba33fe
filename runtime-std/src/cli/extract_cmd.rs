//! `liftfeat extract IMG`: features of one image as JSON or NPZ.

use std::path::PathBuf;

use clap::Args;

use super::activity::Activity;
use super::{keypoint_count, ms, output, paths, CliError, CommonArgs};

/// Arguments of `liftfeat extract`.
#[derive(Args, Debug)]
pub struct ExtractArgs {
    /// The image (PNG, JPEG or PNM).
    image: PathBuf,
    /// Write keypoints, descriptors and normals as JSON.
    #[arg(long, value_name = "JSON", conflicts_with = "npz")]
    json: Option<PathBuf>,
    /// Write them as a NumPy `.npz` (keypoints, scores, descriptors,
    /// descriptors_i8, normals).
    #[arg(long, value_name = "NPZ")]
    npz: Option<PathBuf>,
    #[command(flatten)]
    pub(super) common: CommonArgs,
}

/// Runs `liftfeat extract`.
pub fn run(args: &ExtractArgs) -> Result<(), CliError> {
    let c = &args.common;
    paths::check_outputs(&[
        ("--json", args.json.as_deref()),
        ("--npz", args.npz.as_deref()),
    ])?;
    let activity = Activity::start();
    activity.say(format!("reading {}", args.image.display()));
    let img = c.open(&args.image)?;
    let bytes = c.model_bytes()?;
    activity.say("loading the model");
    let mut ex = c.extractor(&bytes, img.width(), img.height())?;
    let mut f = liftfeat::Features::new();
    activity.say(format!("extracting {}", args.image.display()));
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
        args.image.display(),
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
