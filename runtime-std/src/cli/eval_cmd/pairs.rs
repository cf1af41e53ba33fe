//! `liftfeat eval pairs FILE`: relative-pose AUC on a pairs file.

use std::path::PathBuf;

use clap::Args;
use liftfeat::eval;
use liftfeat::geometry::{self, AlignConfig, Intrinsics, RobustConfig, ESSENTIAL_THRESHOLD_PX};
use liftfeat::vo::MIN_ALIGNED_MATCHES;
use liftfeat::Features;
use serde::Serialize;

use super::{finite, min_max, progress, ReportArgs, PERCENT};
use crate::cli::extractors::Extractors;
use crate::cli::plot::{save_chart, Chart, Series};
use crate::cli::{matcher, output, CliError, CommonArgs};

/// Largest error of the pose recall curve, in degrees.
const RECALL_CURVE_MAX_DEG: u32 = 20;
/// Samples of the pose recall curve per degree.
const RECALL_SAMPLES_PER_DEG: u32 = 2;

/// Arguments of `liftfeat eval pairs`.
#[derive(Args, Debug)]
pub(super) struct PairsArgs {
    /// Pairs file: `path0 path1 rot0 rot1 K0(9) K1(9) T_0to1(16)` per line.
    file: PathBuf,
    /// Folder the image paths are relative to (default: the file's folder).
    #[arg(long, value_name = "DIR")]
    root: Option<PathBuf>,
    /// Epipolar (Sampson) inlier threshold of the essential matrix, in pixels.
    #[arg(long, value_name = "PX", default_value_t = ESSENTIAL_THRESHOLD_PX, value_parser = crate::cli::parse_pixels)]
    epipolar_px: f64,
    /// Scoring of the essential matrix's consensus.
    #[arg(long, value_enum, default_value_t)]
    scoring: crate::cli::ScoringArg,
    /// Align the matches to sub-pixel (translation-only ZNCC of their
    /// patches, as `vo --align`) and estimate each pose from those that align.
    #[arg(long)]
    align: bool,
    #[command(flatten)]
    report: ReportArgs,
    #[command(flatten)]
    pub(super) common: CommonArgs,
}

/// Rotation and translation errors (degrees) and the inlier count of the
/// pose estimated from matched pixels; infinite errors when it fails.
fn pose_errors(
    p0: &[geometry::Point2],
    p1: &[geometry::Point2],
    k0: &Intrinsics,
    k1: &Intrinsics,
    gt: &eval::RigidTransform,
    robust: &RobustConfig,
) -> (f64, f64, usize) {
    match geometry::estimate_pose(p0, p1, k0, k1, robust) {
        Ok(est) => (
            eval::rotation_error_deg(&est.r, &gt.r),
            eval::translation_error_deg(&est.t, &gt.t),
            est.inliers.iter().filter(|&&i| i).count(),
        ),
        Err(_) => (f64::INFINITY, f64::INFINITY, 0),
    }
}

/// One pose pair in the JSON.
#[derive(Serialize)]
struct PoseRecord {
    image0: PathBuf,
    image1: PathBuf,
    matches: usize,
    /// Matches that aligned (`--align`; 0 otherwise).
    aligned: usize,
    inliers: usize,
    /// Degrees, with seed 0; `null` when estimation failed.
    rotation_error: Option<f64>,
    translation_error: Option<f64>,
    pose_error: Option<f64>,
    /// The pose error with each seed 0..seeds.
    seed_pose_errors: Vec<Option<f64>>,
}

/// `liftfeat eval pairs` as JSON.
#[derive(Serialize)]
struct PairsJson {
    file: PathBuf,
    top_k: usize,
    int8: bool,
    /// `--min-side`: smaller images were scaled up to it.
    min_side: Option<u32>,
    max_side: Option<u32>,
    /// The essential matrix's inlier threshold, pixels.
    epipolar_px: f64,
    /// The essential matrix's scoring.
    scoring: crate::cli::ScoringArg,
    /// Matches aligned to sub-pixel before the pose (`--align`).
    align: bool,
    /// Sampler seeds of each pose.
    seeds: u32,
    /// Failed estimates, over all pairs and seeds.
    failed: usize,
    /// AUC at 5, 10, 20 degrees: the mean over the seeds.
    auc: Vec<(f64, f64)>,
    /// AUC at 5, 10, 20 degrees: (threshold, min, max) over the seeds.
    auc_range: Vec<(f64, f64, f64)>,
    /// Recall at 0 ..= 20 degrees, the mean over the seeds.
    recall: Vec<(f64, f64)>,
    pairs: Vec<PoseRecord>,
}

/// Runs `liftfeat eval pairs`.
pub(super) fn run(args: &PairsArgs) -> Result<(), CliError> {
    let c = &args.common;
    args.report.check_outputs()?;
    let pairs = eval::read_pairs(&args.file, args.root.as_deref())?;
    if let Some((i, p)) = pairs
        .iter()
        .enumerate()
        .find(|(_, p)| p.rot0 != 0 || p.rot1 != 0)
    {
        return Err(CliError::Usage(format!(
            "pair {} ({}): EXIF rotations ({}, {}) are not supported; rotate the images and \
             their K beforehand and write 0",
            i + 1,
            p.image0.display(),
            p.rot0,
            p.rot1
        )));
    }
    let bytes = c.model_bytes()?;
    let mut extractors = Extractors::new(c, &bytes, c.explicit_max_side());
    let mut m = matcher(args.report.int8, c.threads())?;
    let robust = RobustConfig::essential()
        .with_threshold_px(args.epipolar_px)
        .with_scoring(args.scoring.into());
    let (mut f0, mut f1) = (Features::new(), Features::new());
    let seeds = args.report.seeds as usize;
    // errors[s][i]: pair i with seed s.
    let mut errors = vec![Vec::with_capacity(pairs.len()); seeds];
    let mut records = Vec::with_capacity(pairs.len());
    let bar = progress(pairs.len(), "pairs");
    for pair in &pairs {
        let (img0, img1) = (c.open(&pair.image0)?, c.open(&pair.image1)?);
        extractors.extract(&img0, &mut f0)?;
        extractors.extract(&img1, &mut f1)?;
        let matches = m.match_features(&f0, &f1)?;
        let (mut p0, mut p1) = geometry::matched_points(&f0, &f1, &matches);
        let mut aligned = 0;
        if args.align {
            let found = geometry::align_matches(
                &img0.view(),
                &img1.view(),
                &p0,
                &p1,
                &AlignConfig::default(),
            )?;
            let (a, q) = geometry::aligned_pairs(&p0, &found);
            aligned = a.len();
            if aligned >= MIN_ALIGNED_MATCHES {
                (p0, p1) = (a, q);
            }
        }
        let (k0, k1) = (
            Intrinsics::from_matrix(&pair.k0),
            Intrinsics::from_matrix(&pair.k1),
        );
        let mut first = None;
        let mut seed_pose_errors = Vec::with_capacity(seeds);
        for (seed, per_seed) in errors.iter_mut().enumerate() {
            let robust = robust.with_seed(seed as u64);
            let (r_err, t_err, inliers) = pose_errors(&p0, &p1, &k0, &k1, &pair.t_0to1, &robust);
            let error = r_err.max(t_err);
            per_seed.push(error);
            seed_pose_errors.push(finite(error));
            first.get_or_insert((r_err, t_err, inliers));
        }
        let (r_err, t_err, inliers) = first.unwrap_or((f64::INFINITY, f64::INFINITY, 0));
        records.push(PoseRecord {
            image0: pair.image0.clone(),
            image1: pair.image1.clone(),
            matches: matches.len(),
            aligned,
            inliers,
            rotation_error: finite(r_err),
            translation_error: finite(t_err),
            pose_error: finite(r_err.max(t_err)),
            seed_pose_errors,
        });
        bar.inc(1);
    }
    bar.finish_and_clear();
    let failed = errors.iter().flatten().filter(|e| !e.is_finite()).count();
    let mean_over_seeds =
        |f: &dyn Fn(&[f64]) -> f64| errors.iter().map(|e| f(e)).sum::<f64>() / seeds as f64;
    let auc: Vec<(f64, f64)> = eval::AUC_THRESHOLDS_DEG
        .iter()
        .map(|&t| (t, mean_over_seeds(&|e| eval::pose_auc(e, t))))
        .collect();
    let auc_range: Vec<(f64, f64, f64)> = eval::AUC_THRESHOLDS_DEG
        .iter()
        .map(|&t| {
            let per_seed: Vec<f64> = errors.iter().map(|e| eval::pose_auc(e, t)).collect();
            let (lo, hi) = min_max(&per_seed);
            (t, lo, hi)
        })
        .collect();
    println!(
        "pairs {}: {} pairs, {} seeds, {failed} failed estimates",
        args.file.display(),
        pairs.len(),
        seeds
    );
    println!("| pairs | AUC@5 | AUC@10 | AUC@20 |");
    println!("|------:|------:|-------:|-------:|");
    println!(
        "| {:>5} | {:5.1} | {:6.1} | {:6.1} |",
        pairs.len(),
        auc[0].1 * PERCENT,
        auc[1].1 * PERCENT,
        auc[2].1 * PERCENT
    );
    if seeds > 1 {
        let range: Vec<String> = auc_range
            .iter()
            .map(|&(t, lo, hi)| format!("AUC@{t}: {:.1}-{:.1}", lo * PERCENT, hi * PERCENT))
            .collect();
        println!("range over the seeds: {}", range.join(", "));
    }
    let recall: Vec<(f64, f64)> = (0..=RECALL_CURVE_MAX_DEG * RECALL_SAMPLES_PER_DEG)
        .map(|i| {
            let t = f64::from(i) / f64::from(RECALL_SAMPLES_PER_DEG);
            (t, mean_over_seeds(&|e| eval::pose_metrics::recall(e, t)))
        })
        .collect();
    if let Some(path) = &args.report.plot {
        let chart = Chart {
            title: "relative pose: recall".into(),
            x_label: "pose error threshold (deg)".into(),
            y_label: "recall (%)".into(),
            x_range: (0.0, f64::from(RECALL_CURVE_MAX_DEG)),
            y_range: (0.0, PERCENT),
            series: vec![Series {
                label: "liftfeat".into(),
                points: recall.iter().map(|&(t, r)| (t, r * PERCENT)).collect(),
            }],
        };
        save_chart(&chart, path)?;
    }
    if let Some(path) = &args.report.json {
        let report = PairsJson {
            file: args.file.clone(),
            top_k: c.top_k().unwrap_or(0),
            int8: args.report.int8,
            min_side: c.min_side,
            max_side: c.max_side,
            epipolar_px: args.epipolar_px,
            scoring: args.scoring,
            align: args.align,
            seeds: args.report.seeds,
            failed,
            auc,
            auc_range,
            recall,
            pairs: records,
        };
        output::write_json(path, &report)?;
    }
    Ok(())
}
