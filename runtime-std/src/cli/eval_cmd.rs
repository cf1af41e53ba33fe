//! `liftfeat eval hpatches DIR` and `liftfeat eval pairs FILE`: the paper's
//! homography and relative-pose benchmarks on sets in the standard layouts
//! (see `liftfeat::eval`), with a progress bar, a table, JSON and a plot.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use liftfeat::eval::{self, HomographyAccuracy, SequenceKind};
use liftfeat::geometry::{self, Intrinsics, RobustConfig, ESSENTIAL_THRESHOLD_PX};
use liftfeat::Features;
use serde::Serialize;

use super::extractors::Extractors;
use super::plot::{save_chart, Chart, Series};
use super::{matcher, output, CliError, CommonArgs};

/// Thresholds of the MHA curve in the plot and the JSON, in pixels.
const MHA_CURVE_PX: std::ops::RangeInclusive<u32> = 1..=10;
/// Largest error of the pose recall curve, in degrees.
const RECALL_CURVE_MAX_DEG: u32 = 20;
/// Samples of the pose recall curve per degree.
const RECALL_SAMPLES_PER_DEG: u32 = 2;
/// Fractions are printed as percentages.
const PERCENT: f64 = 100.0;
/// Most sampler seeds of `eval pairs --seeds`.
const MAX_SEEDS: i64 = 1000;

/// Arguments of `liftfeat eval`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    #[command(subcommand)]
    set: EvalSet,
}

#[derive(Subcommand, Debug)]
enum EvalSet {
    /// Homography accuracy (MHA at 3/5/7 px) on an HPatches-layout folder.
    Hpatches(HpatchesArgs),
    /// Relative pose AUC at 5/10/20 degrees on a pairs file.
    Pairs(PairsArgs),
}

/// Output and matching options of both benchmarks.
#[derive(Args, Debug)]
struct ReportArgs {
    /// Write the summary and every pair's result as JSON.
    #[arg(long, value_name = "JSON")]
    json: Option<PathBuf>,
    /// Plot the accuracy curves to a PNG.
    #[arg(long, value_name = "PNG")]
    plot: Option<PathBuf>,
    /// Match int8 descriptors instead of f32.
    #[arg(long)]
    int8: bool,
}

/// Arguments of `liftfeat eval hpatches`.
#[derive(Args, Debug)]
struct HpatchesArgs {
    /// Folder with `i_*` / `v_*` sequences.
    dir: PathBuf,
    #[command(flatten)]
    report: ReportArgs,
    #[command(flatten)]
    common: CommonArgs,
}

/// Arguments of `liftfeat eval pairs`.
#[derive(Args, Debug)]
struct PairsArgs {
    /// Pairs file: `path0 path1 rot0 rot1 K0(9) K1(9) T_0to1(16)` per line.
    file: PathBuf,
    /// Folder the image paths are relative to (default: the file's folder).
    #[arg(long, value_name = "DIR")]
    root: Option<PathBuf>,
    /// Scale images down so their longest side is at most N pixels (the
    /// MegaDepth-1500 protocol uses 1200); keypoints stay in original pixels.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    max_side: Option<u32>,
    /// Epipolar (Sampson) inlier threshold of the essential matrix, in pixels.
    #[arg(long, value_name = "PX", default_value_t = ESSENTIAL_THRESHOLD_PX, value_parser = super::parse_pixels)]
    epipolar_px: f64,
    /// Scoring of the essential matrix's consensus.
    #[arg(long, value_enum, default_value_t)]
    scoring: super::ScoringArg,
    /// Estimate each pose with sampler seeds 0..N and report the mean AUC
    /// over the seeds with its range: on a small set one seed is one draw.
    #[arg(long, value_name = "N", default_value_t = 1,
          value_parser = clap::value_parser!(u32).range(1..=MAX_SEEDS))]
    seeds: u32,
    #[command(flatten)]
    report: ReportArgs,
    #[command(flatten)]
    common: CommonArgs,
}

/// The options shared with the other subcommands.
pub(super) fn common_mut(args: &mut EvalArgs) -> &mut CommonArgs {
    match &mut args.set {
        EvalSet::Hpatches(a) => &mut a.common,
        EvalSet::Pairs(a) => &mut a.common,
    }
}

/// Runs `liftfeat eval`.
pub fn run(args: &EvalArgs) -> Result<(), CliError> {
    match &args.set {
        EvalSet::Hpatches(a) => hpatches(a),
        EvalSet::Pairs(a) => pairs(a),
    }
}

/// A progress bar over `len` items called `unit`.
pub(super) fn progress(len: usize, unit: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    let template = format!("{{bar:40}} {{pos}}/{{len}} {unit}, {{elapsed}} elapsed, eta {{eta}}");
    if let Ok(style) = ProgressStyle::with_template(&template) {
        bar.set_style(style);
    }
    bar
}

/// A finite value, or `None` (JSON `null`) for a failure.
fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// One HPatches pair in the JSON.
#[derive(Serialize)]
struct HomographyRecord {
    sequence: String,
    kind: &'static str,
    index: usize,
    matches: usize,
    inliers: usize,
    /// Pixels; `null` when estimation failed.
    corner_error: Option<f64>,
}

/// MHA of one split.
#[derive(Serialize)]
struct SplitJson {
    pairs: usize,
    /// MHA at 3, 5, 7 px.
    mha: Vec<(f64, f64)>,
    /// MHA at 1 ..= 10 px.
    curve: Vec<(f64, f64)>,
}

/// `liftfeat eval hpatches` as JSON.
#[derive(Serialize)]
struct HpatchesJson {
    dir: PathBuf,
    top_k: usize,
    int8: bool,
    failed: usize,
    illumination: SplitJson,
    viewpoint: SplitJson,
    overall: SplitJson,
    pairs: Vec<HomographyRecord>,
}

fn split_json(acc: &HomographyAccuracy, kind: Option<SequenceKind>) -> SplitJson {
    let at = |t: f64| (t, acc.mha(kind, t).unwrap_or(0.0));
    SplitJson {
        pairs: acc.count(kind),
        mha: eval::MHA_THRESHOLDS_PX.map(at).to_vec(),
        curve: MHA_CURVE_PX.map(|t| at(f64::from(t))).collect(),
    }
}

fn hpatches(args: &HpatchesArgs) -> Result<(), CliError> {
    let c = &args.common;
    let sequences = eval::read_hpatches(&args.dir)?;
    let total: usize = sequences.iter().map(|s| s.pairs.len()).sum();
    if total == 0 {
        return Err(CliError::Usage(format!(
            "{}: no sequence has an image k in 2..=6 with its H_1_k",
            args.dir.display()
        )));
    }
    let bytes = c.model_bytes()?;
    let mut extractors = Extractors::new(c, &bytes, None);
    let mut m = matcher(args.report.int8, c.threads())?;
    let robust = RobustConfig::homography();
    let (mut f1, mut fk) = (Features::new(), Features::new());
    let mut acc = HomographyAccuracy::new();
    let mut records = Vec::with_capacity(total);
    let bar = progress(total, "pairs");
    for seq in &sequences {
        let img1 = c.open(&seq.reference)?;
        extractors.extract(&img1, &mut f1)?;
        let (w, h) = (img1.width() as f64, img1.height() as f64);
        for pair in &seq.pairs {
            extractors.extract(&c.open(&pair.image)?, &mut fk)?;
            let matches = m.match_features(&f1, &fk)?;
            let (p0, p1) = geometry::matched_points(&f1, &fk, &matches);
            let (error, inliers) = match geometry::estimate_homography(&p0, &p1, &robust) {
                Ok(est) => (
                    eval::corner_error(&est.h, &pair.h_gt, w, h),
                    est.inliers.iter().filter(|&&i| i).count(),
                ),
                Err(_) => (f64::INFINITY, 0),
            };
            acc.push(seq.kind, error);
            records.push(HomographyRecord {
                sequence: seq.name.clone(),
                kind: seq.kind.label(),
                index: pair.index,
                matches: matches.len(),
                inliers,
                corner_error: finite(error),
            });
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    let failed = records.iter().filter(|r| r.corner_error.is_none()).count();
    print_hpatches_table(&args.dir, sequences.len(), failed, &acc);
    if let Some(path) = &args.report.json {
        let report = HpatchesJson {
            dir: args.dir.clone(),
            top_k: c.top_k().unwrap_or(0),
            int8: args.report.int8,
            failed,
            illumination: split_json(&acc, Some(SequenceKind::Illumination)),
            viewpoint: split_json(&acc, Some(SequenceKind::Viewpoint)),
            overall: split_json(&acc, None),
            pairs: records,
        };
        output::write_json(path, &report)?;
    }
    if let Some(path) = &args.report.plot {
        save_chart(&mha_chart(&acc), path)?;
    }
    Ok(())
}

/// The splits of the table and the plot: label and kind (`None` = both).
const SPLITS: [(&str, Option<SequenceKind>); 3] = [
    ("illumination", Some(SequenceKind::Illumination)),
    ("viewpoint", Some(SequenceKind::Viewpoint)),
    ("overall", None),
];

fn print_hpatches_table(
    dir: &std::path::Path,
    sequences: usize,
    failed: usize,
    acc: &HomographyAccuracy,
) {
    println!(
        "HPatches {}: {sequences} sequences, {} pairs, {failed} failed estimates",
        dir.display(),
        acc.count(None)
    );
    println!("| split        | pairs | MHA@3 | MHA@5 | MHA@7 |");
    println!("|--------------|------:|------:|------:|------:|");
    for (label, kind) in SPLITS {
        let n = acc.count(kind);
        let cells: Vec<String> = eval::MHA_THRESHOLDS_PX
            .iter()
            .map(|&t| match acc.mha(kind, t) {
                Some(v) => format!("{:5.1}", v * PERCENT),
                None => "    -".into(),
            })
            .collect();
        println!("| {label:<12} | {n:>5} | {} |", cells.join(" | "));
    }
}

fn mha_chart(acc: &HomographyAccuracy) -> Chart {
    let series = SPLITS
        .iter()
        .filter(|(_, kind)| acc.count(*kind) > 0)
        .map(|&(label, kind)| Series {
            label: label.into(),
            points: MHA_CURVE_PX
                .map(|t| {
                    let t = f64::from(t);
                    (t, acc.mha(kind, t).unwrap_or(0.0) * PERCENT)
                })
                .collect(),
        })
        .collect();
    Chart {
        title: "HPatches: mean homography accuracy".into(),
        x_label: "corner error threshold (px)".into(),
        y_label: "MHA (%)".into(),
        x_range: (
            f64::from(*MHA_CURVE_PX.start()),
            f64::from(*MHA_CURVE_PX.end()),
        ),
        y_range: (0.0, PERCENT),
        series,
    }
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
    max_side: Option<u32>,
    /// The essential matrix's inlier threshold, pixels.
    epipolar_px: f64,
    /// The essential matrix's scoring.
    scoring: super::ScoringArg,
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

fn pairs(args: &PairsArgs) -> Result<(), CliError> {
    let c = &args.common;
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
    let max_side = args.max_side.map(|s| s as usize);
    let mut extractors = Extractors::new(c, &bytes, max_side);
    let mut m = matcher(args.report.int8, c.threads())?;
    let robust = RobustConfig::essential()
        .with_threshold_px(args.epipolar_px)
        .with_scoring(args.scoring.into());
    let (mut f0, mut f1) = (Features::new(), Features::new());
    let seeds = args.seeds as usize;
    // errors[s][i]: pair i with seed s.
    let mut errors = vec![Vec::with_capacity(pairs.len()); seeds];
    let mut records = Vec::with_capacity(pairs.len());
    let bar = progress(pairs.len(), "pairs");
    for pair in &pairs {
        extractors.extract(&c.open(&pair.image0)?, &mut f0)?;
        extractors.extract(&c.open(&pair.image1)?, &mut f1)?;
        let matches = m.match_features(&f0, &f1)?;
        let (p0, p1) = geometry::matched_points(&f0, &f1, &matches);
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
            let a = errors.iter().map(|e| eval::pose_auc(e, t));
            (
                t,
                a.clone().fold(f64::INFINITY, f64::min),
                a.fold(f64::NEG_INFINITY, f64::max),
            )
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
            max_side: args.max_side,
            epipolar_px: args.epipolar_px,
            scoring: args.scoring,
            seeds: args.seeds,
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
