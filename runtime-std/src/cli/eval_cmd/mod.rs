//! `liftfeat eval hpatches DIR` and `liftfeat eval pairs FILE`: the paper's
//! homography and relative-pose benchmarks on sets in the standard layouts
//! (see `liftfeat::eval`), with a progress bar, a table, JSON and a plot.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use super::{CliError, CommonArgs};

mod hpatches;
mod pairs;

/// Fractions are printed as percentages.
pub(super) const PERCENT: f64 = 100.0;
/// Most sampler seeds of `--seeds`.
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
    Hpatches(hpatches::HpatchesArgs),
    /// Relative pose AUC at 5/10/20 degrees on a pairs file.
    Pairs(pairs::PairsArgs),
}

/// Output and matching options of both benchmarks.
#[derive(Args, Debug)]
pub(super) struct ReportArgs {
    /// Write the summary and every pair's result as JSON.
    #[arg(long, value_name = "JSON")]
    pub(super) json: Option<PathBuf>,
    /// Plot the accuracy curves to a picture (.png, .jpg or .jpeg).
    #[arg(long, value_name = "PICTURE")]
    pub(super) plot: Option<PathBuf>,
    /// Match the int8 descriptors (exact integer dot products) instead of
    /// the f32 ones. The network's weights are `--precision`.
    #[arg(long = "int8-descriptors")]
    pub(super) int8: bool,
    /// Estimate each homography or pose with sampler seeds 0..N and report
    /// the mean over the seeds with its range: on a small set one seed is
    /// one draw.
    #[arg(long, value_name = "N", default_value_t = 1,
          value_parser = clap::value_parser!(u32).range(1..=MAX_SEEDS))]
    pub(super) seeds: u32,
}

impl ReportArgs {
    /// Checks `--json` and `--plot` before the work.
    pub(super) fn check_outputs(&self) -> Result<(), CliError> {
        crate::cli::paths::check_outputs(&[("--json", self.json.as_deref())])?;
        crate::cli::paths::check_picture("--plot", self.plot.as_deref())
    }
}

/// The options shared with the other subcommands.
pub(in crate::cli) fn common_mut(args: &mut EvalArgs) -> &mut CommonArgs {
    match &mut args.set {
        EvalSet::Hpatches(a) => &mut a.common,
        EvalSet::Pairs(a) => &mut a.common,
    }
}

/// Runs `liftfeat eval`.
pub fn run(args: &EvalArgs) -> Result<(), CliError> {
    match &args.set {
        EvalSet::Hpatches(a) => hpatches::run(a),
        EvalSet::Pairs(a) => pairs::run(a),
    }
}

/// A progress bar over `len` items called `unit`.
pub(in crate::cli) fn progress(len: usize, unit: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    let template = format!("{{bar:40}} {{pos}}/{{len}} {unit}, {{elapsed}} elapsed, eta {{eta}}");
    if let Ok(style) = ProgressStyle::with_template(&template) {
        bar.set_style(style);
    }
    bar
}

/// A finite value, or `None` (JSON `null`) for a failure.
pub(super) fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// The mean of `values` (0 for none).
pub(super) fn mean(values: &[f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.iter().sum::<f64>() / values.len() as f64
}

/// The smallest and the largest of `values`.
pub(super) fn min_max(values: &[f64]) -> (f64, f64) {
    values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        })
}
