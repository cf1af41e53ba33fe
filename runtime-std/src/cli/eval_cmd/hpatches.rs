//! `liftfeat eval hpatches DIR`: mean homography accuracy (MHA) on an
//! HPatches-layout folder, over one or more sampler seeds.

use std::path::PathBuf;

use clap::Args;
use liftfeat::eval::{self, HomographyAccuracy, SequenceKind};
use liftfeat::geometry::{self, AlignConfig, RobustConfig};
use liftfeat::Features;
use serde::Serialize;

use super::{finite, mean, min_max, progress, ReportArgs, PERCENT};
use crate::cli::extractors::Extractors;
use crate::cli::plot::{save_chart, Chart, Series};
use crate::cli::{matcher, output, CliError, CommonArgs};

/// Thresholds of the MHA curve in the plot and the JSON, in pixels.
const MHA_CURVE_PX: std::ops::RangeInclusive<u32> = 1..=10;

/// Arguments of `liftfeat eval hpatches`.
#[derive(Args, Debug)]
pub(super) struct HpatchesArgs {
    /// Folder with `i_*` / `v_*` sequences.
    dir: PathBuf,
    /// Refine each homography by guided patch alignment
    /// (`refine_homography_by_alignment`): the matched image-1 points are
    /// re-found by their image-1 patch under the first estimate, and the
    /// homography is estimated again from them. Where fewer than 4 align,
    /// the first estimate stays.
    #[arg(long)]
    align: bool,
    #[command(flatten)]
    report: ReportArgs,
    #[command(flatten)]
    pub(super) common: CommonArgs,
}

/// One HPatches pair in the JSON.
#[derive(Serialize)]
struct HomographyRecord {
    sequence: String,
    kind: &'static str,
    index: usize,
    matches: usize,
    inliers: usize,
    /// Pixels, with seed 0; `null` when estimation failed.
    corner_error: Option<f64>,
    /// The corner error with each seed 0..seeds.
    seed_corner_errors: Vec<Option<f64>>,
}

/// MHA of one split.
#[derive(Serialize)]
struct SplitJson {
    pairs: usize,
    /// MHA at 3, 5, 7 px: the mean over the seeds.
    mha: Vec<(f64, f64)>,
    /// MHA at 3, 5, 7 px: (threshold, min, max) over the seeds.
    mha_range: Vec<(f64, f64, f64)>,
    /// MHA at 1 ..= 10 px, the mean over the seeds.
    curve: Vec<(f64, f64)>,
}

/// `liftfeat eval hpatches` as JSON.
#[derive(Serialize)]
struct HpatchesJson {
    dir: PathBuf,
    top_k: usize,
    int8: bool,
    /// `--min-side`: smaller images were scaled up to it.
    min_side: Option<u32>,
    /// Homographies refined by guided patch alignment (`--align`).
    align: bool,
    /// Sampler seeds of each homography.
    seeds: u32,
    /// Failed estimates, over all pairs and seeds.
    failed: usize,
    illumination: SplitJson,
    viewpoint: SplitJson,
    overall: SplitJson,
    pairs: Vec<HomographyRecord>,
}

/// Every pair's corner error, once per sampler seed (`0` is seed 0).
struct SeedAccuracy(Vec<HomographyAccuracy>);

impl SeedAccuracy {
    /// Pairs of `kind` (`None` = both).
    fn count(&self, kind: Option<SequenceKind>) -> usize {
        self.0.first().map_or(0, |acc| acc.count(kind))
    }

    /// MHA of one split at `threshold` under each seed (0 for an empty split).
    fn per_seed(&self, kind: Option<SequenceKind>, threshold: f64) -> Vec<f64> {
        self.0
            .iter()
            .map(|acc| acc.mha(kind, threshold).unwrap_or(0.0))
            .collect()
    }

    /// MHA at `threshold`, the mean over the seeds.
    fn mha(&self, kind: Option<SequenceKind>, threshold: f64) -> f64 {
        mean(&self.per_seed(kind, threshold))
    }

    fn split_json(&self, kind: Option<SequenceKind>) -> SplitJson {
        let at = |t: f64| (t, self.mha(kind, t));
        SplitJson {
            pairs: self.count(kind),
            mha: eval::MHA_THRESHOLDS_PX.map(at).to_vec(),
            mha_range: eval::MHA_THRESHOLDS_PX
                .map(|t| {
                    let (lo, hi) = min_max(&self.per_seed(kind, t));
                    (t, lo, hi)
                })
                .to_vec(),
            curve: MHA_CURVE_PX.map(|t| at(f64::from(t))).collect(),
        }
    }
}

/// Runs `liftfeat eval hpatches`.
pub(super) fn run(args: &HpatchesArgs) -> Result<(), CliError> {
    let c = &args.common;
    args.report.check_outputs()?;
    let sequences = eval::read_hpatches(&args.dir)?;
    let total: usize = sequences.iter().map(|s| s.pairs.len()).sum();
    if total == 0 {
        return Err(CliError::Usage(format!(
            "{}: no sequence has an image k in 2..=6 with its H_1_k",
            args.dir.display()
        )));
    }
    let bytes = c.model_bytes()?;
    let mut extractors = Extractors::new(c, &bytes, c.explicit_max_side());
    let mut m = matcher(args.report.int8, c.threads())?;
    let robust = RobustConfig::homography();
    let (mut f1, mut fk) = (Features::new(), Features::new());
    let mut accs = SeedAccuracy(vec![HomographyAccuracy::new(); args.report.seeds as usize]);
    let mut records = Vec::with_capacity(total);
    let bar = progress(total, "pairs");
    for seq in &sequences {
        let img1 = c.open(&seq.reference)?;
        extractors.extract(&img1, &mut f1)?;
        let (w, h) = (img1.width() as f64, img1.height() as f64);
        for pair in &seq.pairs {
            let img_k = c.open(&pair.image)?;
            extractors.extract(&img_k, &mut fk)?;
            let matches = m.match_features(&f1, &fk)?;
            let (p0, p1) = geometry::matched_points(&f1, &fk, &matches);
            let mut first = None;
            let mut seed_corner_errors = Vec::with_capacity(accs.0.len());
            for (seed, acc) in accs.0.iter_mut().enumerate() {
                let robust = robust.with_seed(seed as u64);
                let estimate = geometry::estimate_homography(&p0, &p1, &robust).map(|first| {
                    if !args.align {
                        return first;
                    }
                    geometry::refine_homography_by_alignment(
                        &img1.view(),
                        &img_k.view(),
                        &p0,
                        &first.h,
                        &robust,
                        &AlignConfig::default(),
                    )
                    .unwrap_or(first)
                });
                let (error, inliers) = match estimate {
                    Ok(est) => (
                        eval::corner_error(&est.h, &pair.h_gt, w, h),
                        est.inliers.iter().filter(|&&i| i).count(),
                    ),
                    Err(_) => (f64::INFINITY, 0),
                };
                acc.push(seq.kind, error);
                seed_corner_errors.push(finite(error));
                first.get_or_insert((error, inliers));
            }
            let (error, inliers) = first.unwrap_or((f64::INFINITY, 0));
            records.push(HomographyRecord {
                sequence: seq.name.clone(),
                kind: seq.kind.label(),
                index: pair.index,
                matches: matches.len(),
                inliers,
                corner_error: finite(error),
                seed_corner_errors,
            });
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    let failed = records
        .iter()
        .flat_map(|r| &r.seed_corner_errors)
        .filter(|e| e.is_none())
        .count();
    if args.align {
        println!("homographies refined by guided patch alignment (--align)");
    }
    print_table(&args.dir, sequences.len(), failed, &accs);
    if let Some(path) = &args.report.json {
        let report = HpatchesJson {
            dir: args.dir.clone(),
            top_k: c.top_k().unwrap_or(0),
            int8: args.report.int8,
            min_side: c.min_side,
            align: args.align,
            seeds: args.report.seeds,
            failed,
            illumination: accs.split_json(Some(SequenceKind::Illumination)),
            viewpoint: accs.split_json(Some(SequenceKind::Viewpoint)),
            overall: accs.split_json(None),
            pairs: records,
        };
        output::write_json(path, &report)?;
    }
    if let Some(path) = &args.report.plot {
        save_chart(&mha_chart(&accs), path)?;
    }
    Ok(())
}

/// The splits of the table and the plot: label and kind (`None` = both).
const SPLITS: [(&str, Option<SequenceKind>); 3] = [
    ("illumination", Some(SequenceKind::Illumination)),
    ("viewpoint", Some(SequenceKind::Viewpoint)),
    ("overall", None),
];

fn print_table(dir: &std::path::Path, sequences: usize, failed: usize, accs: &SeedAccuracy) {
    println!(
        "HPatches {}: {sequences} sequences, {} pairs, {} seeds, {failed} failed estimates",
        dir.display(),
        accs.count(None),
        accs.0.len()
    );
    println!("| split        | pairs | MHA@3 | MHA@5 | MHA@7 |");
    println!("|--------------|------:|------:|------:|------:|");
    for (label, kind) in SPLITS {
        let n = accs.count(kind);
        let cells: Vec<String> = eval::MHA_THRESHOLDS_PX
            .iter()
            .map(|&t| match n {
                0 => "    -".into(),
                _ => format!("{:5.1}", accs.mha(kind, t) * PERCENT),
            })
            .collect();
        println!("| {label:<12} | {n:>5} | {} |", cells.join(" | "));
    }
    if accs.0.len() > 1 {
        for (label, kind) in SPLITS.iter().filter(|(_, kind)| accs.count(*kind) > 0) {
            let range: Vec<String> = eval::MHA_THRESHOLDS_PX
                .iter()
                .map(|&t| {
                    let (lo, hi) = min_max(&accs.per_seed(*kind, t));
                    format!("MHA@{t}: {:.1}-{:.1}", lo * PERCENT, hi * PERCENT)
                })
                .collect();
            println!("range over the seeds, {label}: {}", range.join(", "));
        }
    }
}

fn mha_chart(accs: &SeedAccuracy) -> Chart {
    let series = SPLITS
        .iter()
        .filter(|(_, kind)| accs.count(*kind) > 0)
        .map(|&(label, kind)| Series {
            label: label.into(),
            points: MHA_CURVE_PX
                .map(|t| {
                    let t = f64::from(t);
                    (t, accs.mha(kind, t) * PERCENT)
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
