//! `liftfeat match A B`: features of both images, MNN matches, summary line,
//! optional homography, picture and JSON.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use liftfeat::{Features, StageTimings};

use super::{keypoint_count, match_homography, matcher, ms, output, picture, CliError, CommonArgs};

/// Arguments of `liftfeat match`.
#[derive(Args, Debug)]
pub struct MatchArgs {
    /// First image (PNG, JPEG or PNM).
    a: PathBuf,
    /// Second image.
    b: PathBuf,
    /// Write a picture of the matches (PNG), images side by side.
    #[arg(long, value_name = "PNG")]
    out: Option<PathBuf>,
    /// Write keypoints and matches as JSON.
    #[arg(long, value_name = "JSON")]
    json: Option<PathBuf>,
    /// Match int8 descriptors instead of f32.
    #[arg(long)]
    int8: bool,
    /// Estimate the homography from A to B (LO-RANSAC, MSAC, 3 px): print it
    /// and its inliers, and write it into the JSON. For planar scenes or
    /// pure rotations.
    #[arg(long)]
    homography: bool,
    /// Refine that homography by guided patch alignment: each match is
    /// re-found to sub-pixel in B near where the first estimate puts it.
    #[arg(long, requires = "homography")]
    align: bool,
    #[command(flatten)]
    pub(super) common: CommonArgs,
}

/// Runs `liftfeat match`.
pub fn run(args: &MatchArgs) -> Result<(), CliError> {
    let c = &args.common;
    let (img_a, img_b) = (c.open(&args.a)?, c.open(&args.b)?);
    let bytes = c.model_bytes()?;
    let t_load = Instant::now();
    let mut ex_a = c.extractor(&bytes, img_a.width(), img_a.height())?;
    let same_input = c.input_for(img_a.width(), img_a.height())?
        == c.input_for(img_b.width(), img_b.height())?;
    let mut ex_b = if same_input {
        None
    } else {
        Some(c.extractor(&bytes, img_b.width(), img_b.height())?)
    };
    let load = t_load.elapsed();

    let (mut fa, mut fb) = (Features::new(), Features::new());
    let ta = ex_a.extract_into(&img_a.view(), &mut fa)?;
    let tb = match ex_b.as_mut() {
        Some(ex) => ex.extract_into(&img_b.view(), &mut fb)?,
        None => ex_a.extract_into(&img_b.view(), &mut fb)?,
    };
    let t_match = Instant::now();
    let matches = matcher(args.int8, c.threads())?.match_features(&fa, &fb)?;
    let matching = t_match.elapsed();

    let sum = |f: fn(&StageTimings) -> std::time::Duration| ms(f(&ta) + f(&tb));
    println!(
        "{}: {}, {}: {}, {} matches{} | load {:.1} ms, preprocess {:.1} ms, \
         network {:.1} ms, decode {:.1} ms, sampling {:.1} ms, matching {:.1} ms",
        args.a.display(),
        keypoint_count(&fa),
        args.b.display(),
        keypoint_count(&fb),
        matches.len(),
        if args.int8 { " (int8)" } else { "" },
        ms(load),
        sum(|t| t.preprocess),
        sum(|t| t.network),
        sum(|t| t.decode),
        sum(|t| t.sampling),
        ms(matching),
    );
    let homography = args.homography.then(|| {
        let report = match_homography::estimate(
            &img_a.view(),
            &img_b.view(),
            &fa,
            &fb,
            &matches,
            args.align,
        );
        println!("{}", report.summary());
        report
    });
    if let Some(path) = &args.out {
        picture::matches_png(&img_a.view(), &img_b.view(), &fa, &fb, &matches, path)?;
    }
    if let Some(path) = &args.json {
        let report = output::MatchReport::new(&fa, &fb, &matches).with_homography(homography);
        output::write_json(path, &report)?;
    }
    Ok(())
}
