//! `liftfeat match A B`: features of both images, MNN matches, summary line,
//! optional homography, picture and JSON.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use liftfeat::{Features, MatchOptions, Matcher, Precision, StageTimings};

use super::activity::Activity;
use super::picture::{MatchPicture, DEFAULT_MAX_LINES};
use super::{
    keypoint_count, match_fundamental, match_homography, ms, output, paths, picture, CliError,
    CommonArgs,
};

/// Arguments of `liftfeat match`.
#[derive(Args, Debug)]
pub struct MatchArgs {
    /// First image (PNG, JPEG or PNM).
    a: PathBuf,
    /// Second image.
    b: PathBuf,
    /// Write a picture of the matches, images side by side: PNG or JPEG
    /// after the extension (.png, .jpg, .jpeg). With `--homography` or
    /// `--fundamental`, inliers are green and outliers red.
    #[arg(long, value_name = "PICTURE")]
    out: Option<PathBuf>,
    /// Most match lines in the picture, an even spread over the matches
    /// (inliers first); 0 draws all.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_MAX_LINES)]
    max_lines: usize,
    /// Write keypoints and matches as JSON.
    #[arg(long, value_name = "JSON")]
    json: Option<PathBuf>,
    /// Match the int8 descriptors (exact integer dot products) instead of
    /// the f32 ones. The network's weights are `--precision`.
    #[arg(long = "int8-descriptors")]
    int8: bool,
    /// Lowe's ratio test on descriptor distances, in (0, 1]: keep a match
    /// only if its distance is below this times the second best's
    /// (e.g. 0.8); 1 is off [default: off].
    #[arg(long, value_name = "R", value_parser = parse_ratio)]
    ratio: Option<f32>,
    /// Keep a match only if its cosine similarity is above this, in
    /// [-1, 1]; 0 or below is off [default: off].
    #[arg(long, value_name = "S", value_parser = parse_similarity)]
    min_similarity: Option<f32>,
    /// Estimate the homography from A to B (LO-RANSAC, MSAC, 3 px): print it
    /// and its inliers, and write it into the JSON. For planar scenes or
    /// pure rotations. An estimate with fewer than 15 inliers or under 20 %
    /// of the matches is reported as unreliable.
    #[arg(long)]
    homography: bool,
    /// Estimate the fundamental matrix from A to B (RANSAC, MSAC, 1 px
    /// Sampson distance): the epipolar geometry of any two views of a still
    /// scene, stereo included. Prints its inliers and writes it into the
    /// JSON; an estimate with fewer than 15 inliers or under 20 % of the
    /// matches is reported as unreliable.
    #[arg(long, conflicts_with = "homography")]
    fundamental: bool,
    /// Refine that homography by guided patch alignment: each match is
    /// re-found to sub-pixel in B near where the first estimate puts it.
    #[arg(long, requires = "homography")]
    align: bool,
    #[command(flatten)]
    pub(super) common: CommonArgs,
}

/// `--ratio`: a number in (0, 1].
fn parse_ratio(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if v > 0.0 && v <= 1.0 => Ok(v),
        Ok(v) => Err(format!("the ratio must be in (0, 1], found {v}")),
        Err(e) => Err(format!("`{s}`: {e}")),
    }
}

/// `--min-similarity`: a number in [-1, 1].
fn parse_similarity(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if (-1.0..=1.0).contains(&v) => Ok(v),
        Ok(v) => Err(format!("the similarity must be in [-1, 1], found {v}")),
        Err(e) => Err(format!("`{s}`: {e}")),
    }
}

impl MatchArgs {
    /// The matcher of `--int8-descriptors`, `--ratio` and `--min-similarity`.
    fn matcher(&self) -> Result<Matcher, CliError> {
        let precision = if self.int8 {
            Precision::Int8
        } else {
            Precision::F32
        };
        let mut options = MatchOptions::new()
            .with_precision(precision)
            .with_threads(self.common.threads());
        if let Some(r) = self.ratio {
            options = options.with_ratio(r);
        }
        if let Some(s) = self.min_similarity {
            options = options.with_min_cossim(s);
        }
        Ok(Matcher::new(options)?)
    }
}

/// Runs `liftfeat match`.
pub fn run(args: &MatchArgs) -> Result<(), CliError> {
    let c = &args.common;
    paths::check_picture("--out", args.out.as_deref())?;
    paths::check_outputs(&[("--json", args.json.as_deref())])?;
    let activity = Activity::start();
    activity.say(format!(
        "reading {} and {}",
        args.a.display(),
        args.b.display()
    ));
    let (img_a, img_b) = (c.open(&args.a)?, c.open(&args.b)?);
    let bytes = c.model_bytes()?;
    activity.say("loading the model");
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
    activity.say(format!("extracting {}", args.a.display()));
    let ta = ex_a.extract_into(&img_a.view(), &mut fa)?;
    activity.say(format!("extracting {}", args.b.display()));
    let tb = match ex_b.as_mut() {
        Some(ex) => ex.extract_into(&img_b.view(), &mut fb)?,
        None => ex_a.extract_into(&img_b.view(), &mut fb)?,
    };
    activity.say("matching");
    let t_match = Instant::now();
    let matches = args.matcher()?.match_features(&fa, &fb)?;
    let matching = t_match.elapsed();

    let sum = |f: fn(&StageTimings) -> std::time::Duration| ms(f(&ta) + f(&tb));
    let homography = args.homography.then(|| {
        activity.say("estimating the homography");
        match_homography::estimate(&img_a.view(), &img_b.view(), &fa, &fb, &matches, args.align)
    });
    let fundamental = args.fundamental.then(|| {
        activity.say("estimating the fundamental matrix");
        match_fundamental::estimate(&fa, &fb, &matches)
    });
    if let Some(path) = &args.out {
        activity.say("drawing the picture");
        let picture = MatchPicture {
            fa: &fa,
            fb: &fb,
            matches: &matches,
            inliers: homography
                .as_ref()
                .and_then(|h| h.inliers())
                .or_else(|| fundamental.as_ref().and_then(|f| f.inliers())),
            max_lines: args.max_lines,
        };
        picture::save_matches(&img_a.view(), &img_b.view(), &picture, path)?;
    }
    drop(activity);
    println!(
        "{}: {}, {}: {}, {} matches{} | load {:.1} ms, preprocess {:.1} ms, \
         network {:.1} ms, decode {:.1} ms, sampling {:.1} ms, matching {:.1} ms",
        args.a.display(),
        keypoint_count(&fa),
        args.b.display(),
        keypoint_count(&fb),
        matches.len(),
        if args.int8 { " (int8 descriptors)" } else { "" },
        ms(load),
        sum(|t| t.preprocess),
        sum(|t| t.network),
        sum(|t| t.decode),
        sum(|t| t.sampling),
        ms(matching),
    );
    if let Some(report) = &homography {
        println!("{}", report.summary());
    }
    if let Some(report) = &fundamental {
        println!("{}", report.summary());
    }
    if let Some(path) = &args.json {
        let report = output::MatchReport::new(&fa, &fb, &matches)
            .with_homography(homography)
            .with_fundamental(fundamental);
        output::write_json(path, &report)?;
    }
    Ok(())
}
