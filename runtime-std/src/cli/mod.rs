//! Argument parsing and the shared pieces of the subcommands.

mod bench_cmd;
mod board_args;
mod compile_cmd;
mod eval_cmd;
mod extract_cmd;
mod extractors;
mod framebuffer;
mod match_cmd;
mod match_homography;
mod npz;
mod output;
mod picture;
mod plot;
mod vo_cmd;

use std::borrow::Cow;
use std::path::PathBuf;
use std::time::Duration;

use clap::{Args, Parser, Subcommand};
use liftfeat::{
    BoardError, BoardProfile, Error, ExtractConfig, Extractor, Features, Image, MatchOptions,
    Matcher, Model, ModelConfig, Precision, ResizeMode, DEFAULT_MAX_PIXELS,
};

/// Keypoints kept per image unless `--top-k` says otherwise (the paper's evaluations).
const DEFAULT_TOP_K: usize = 4096;
/// Largest `--min-side`, pixels: a sanity bound; `--max-pixels` still applies
/// to the scaled image.
const MAX_MIN_SIDE: i64 = 16_384;
/// Milliseconds per second, for printing durations.
const MS_PER_S: f64 = 1e3;

/// LiftFeat local features and matching.
#[derive(Parser, Debug)]
#[command(name = "liftfeat", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Match two images: prints a summary, optionally writes a picture and JSON.
    Match(match_cmd::MatchArgs),
    /// Extract the features of one image.
    Extract(extract_cmd::ExtractArgs),
    /// Median per-stage timings on a synthetic image pair.
    Bench(bench_cmd::BenchArgs),
    /// Benchmarks in the standard layouts: HPatches homographies, pose pairs.
    Eval(eval_cmd::EvalArgs),
    /// Frame-to-frame visual odometry over a folder of frames.
    Vo(vo_cmd::VoArgs),
    /// Compile a model for one input size: a file `--model` loads faster.
    Compile(compile_cmd::CompileArgs),
}

/// Options shared by every subcommand.
#[derive(Args, Debug, Clone)]
pub struct CommonArgs {
    /// ONNX model (or one compiled by `liftfeat compile`) to use instead of
    /// the embedded default.
    #[arg(long, value_name = "PATH")]
    model: Option<PathBuf>,
    /// Keypoints kept per image, best first, with sub-pixel positions and
    /// none within 4 px of the border; 0 runs the reference pipeline: every
    /// keypoint above the threshold in row-major order, whole pixels, border
    /// included [default: 4096, or the board's].
    #[arg(long)]
    top_k: Option<usize>,
    /// Detection threshold on the keypoint score.
    #[arg(long, default_value_t = liftfeat::DEFAULT_THRESHOLD)]
    threshold: f32,
    /// Threads for the network's matrix products [default: 1, or the board's].
    #[arg(long)]
    threads: Option<usize>,
    /// Board profile (boards/NAME.toml): its threads, core pinning, largest
    /// network input and top-k; explicit flags win.
    #[arg(long, value_name = "NAME")]
    board: Option<String>,
    /// Cores to pin the board's threads to, e.g. 4-7 or 0,2; `none`: no pinning.
    #[arg(long, value_name = "LIST", requires = "board", value_parser = board_args::parse_cores)]
    cores: Option<board_args::CoreList>,
    /// Largest accepted image, in pixels.
    #[arg(long, default_value_t = DEFAULT_MAX_PIXELS)]
    max_pixels: usize,
    /// Scale smaller images up (bilinear) so their longest side is at least
    /// N pixels; keypoints stay in original pixels. Small images (the
    /// 256-px pairs of the model card) give more, and better placed,
    /// keypoints at 512 (runtime-std/models/MODEL.md, "Session 25").
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=MAX_MIN_SIDE))]
    min_side: Option<u32>,
    /// Leave the network's first stages to tract instead of liftfeat's
    /// SIMD kernels (the native stem; same outputs up to rounding).
    #[arg(long)]
    no_native_stem: bool,
    /// Leave the network's normal head to tract instead of liftfeat's SIMD
    /// kernels (the native normal head; same outputs up to rounding).
    #[arg(long)]
    no_native_normals: bool,
    /// The board profile in force, set by `apply_board`.
    #[arg(skip)]
    profile: Option<BoardProfile>,
}

/// Errors of the command-line tool.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// From the library.
    #[error(transparent)]
    Lib(#[from] Error),
    /// A file could not be written.
    #[error("cannot write {path}: {reason}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The arguments do not make sense together.
    #[error("{0}")]
    Usage(String),
    /// `--board`: unknown name, or its settings could not be installed.
    #[error(transparent)]
    Board(#[from] BoardError),
}

/// Parses the arguments and runs the subcommand.
pub fn run() -> Result<(), CliError> {
    let mut command = Cli::parse().command;
    command.common_mut().apply_board()?;
    match command {
        Command::Match(a) => match_cmd::run(&a),
        Command::Extract(a) => extract_cmd::run(&a),
        Command::Bench(a) => bench_cmd::run(&a),
        Command::Eval(a) => eval_cmd::run(&a),
        Command::Vo(a) => vo_cmd::run(&a),
        Command::Compile(a) => compile_cmd::run(&a),
    }
}

impl Command {
    /// The options every subcommand shares.
    fn common_mut(&mut self) -> &mut CommonArgs {
        match self {
            Command::Match(a) => &mut a.common,
            Command::Extract(a) => &mut a.common,
            Command::Bench(a) => &mut a.common,
            Command::Eval(a) => eval_cmd::common_mut(a),
            Command::Vo(a) => &mut a.common,
            Command::Compile(a) => &mut a.common,
        }
    }
}

impl CommonArgs {
    /// The ONNX bytes: `--model` or the embedded default.
    fn model_bytes(&self) -> Result<Cow<'static, [u8]>, CliError> {
        match &self.model {
            Some(path) => Ok(Cow::Owned(liftfeat::model::integrity::read_verified(path)?)),
            None => embedded_model(),
        }
    }

    /// The extractor settings: the users' defaults (border margin,
    /// sub-pixel positions), or with `--top-k 0` the reference pipeline.
    fn extract_config(&self) -> ExtractConfig {
        let base = match self.top_k() {
            Some(_) => ExtractConfig::new(),
            None => ExtractConfig::reference(),
        };
        base.with_threshold(self.threshold)
            .with_top_k(self.top_k())
            .with_max_pixels(self.max_pixels)
    }

    /// Model input and resize mode for `width x height` images: their size
    /// padded to multiples of 32, as the reference pads; with `--min-side`,
    /// scaled up first if smaller; with `--board`, scaled down if larger than
    /// the board's input.
    ///
    /// # Errors
    /// [`CliError::Usage`] if `--min-side` would scale the image above
    /// `--max-pixels`.
    fn input_for(
        &self,
        width: usize,
        height: usize,
    ) -> Result<(ModelConfig, ResizeMode), CliError> {
        let (w, h) = self.upscaled(width, height)?;
        let (config, resize) = match &self.profile {
            // The board's threads are tract's default pool (installed).
            Some(p) => p.input_for(w, h),
            None => (
                ModelConfig::for_image(w, h).with_threads(self.threads()),
                ResizeMode::Pad,
            ),
        };
        let resize = if (w, h) == (width, height) {
            resize
        } else {
            ResizeMode::Fit
        };
        Ok((self.with_native_choices(config), resize))
    }

    /// The size `--min-side` runs a `width x height` image at (unchanged
    /// when it is large enough or the flag is absent).
    ///
    /// # Errors
    /// [`CliError::Usage`] if the scaled image is above `--max-pixels`.
    fn upscaled(&self, width: usize, height: usize) -> Result<(usize, usize), CliError> {
        let Some(side) = self.min_side.map(|s| s as usize) else {
            return Ok((width, height));
        };
        if width.max(height) >= side {
            return Ok((width, height));
        }
        let (w, h) = liftfeat::scaled_to_longest_side(width, height, side);
        if w.saturating_mul(h) > self.max_pixels {
            return Err(CliError::Usage(format!(
                "--min-side {side} would scale {width}x{height} to {w}x{h}, above --max-pixels {}",
                self.max_pixels
            )));
        }
        Ok((w, h))
    }

    /// `config` with the `--no-native-stem` and `--no-native-normals`
    /// choices.
    fn with_native_choices(&self, config: ModelConfig) -> ModelConfig {
        config
            .with_native_stem(!self.no_native_stem)
            .with_native_normals(!self.no_native_normals)
    }

    /// An extractor for images of `width x height` (see [`Self::input_for`]).
    fn extractor(&self, bytes: &[u8], width: usize, height: usize) -> Result<Extractor, CliError> {
        let (config, resize) = self.input_for(width, height)?;
        let model = Model::from_bytes(bytes, config)?;
        Ok(Extractor::new(
            model,
            self.extract_config().with_resize(resize),
        )?)
    }

    /// Reads an image with this command's pixel limit.
    fn open(&self, path: &PathBuf) -> Result<Image, CliError> {
        Ok(Image::open(path, self.max_pixels)?)
    }
}

/// A matcher for the `--int8` flag, on `threads` threads.
fn matcher(int8: bool, threads: usize) -> Result<Matcher, CliError> {
    let precision = if int8 {
        Precision::Int8
    } else {
        Precision::F32
    };
    Ok(Matcher::new(
        MatchOptions::new()
            .with_precision(precision)
            .with_threads(threads),
    )?)
}

#[cfg(feature = "embedded-model")]
fn embedded_model() -> Result<Cow<'static, [u8]>, CliError> {
    liftfeat::verify_embedded_model()?;
    Ok(Cow::Borrowed(liftfeat::EMBEDDED_MODEL))
}

#[cfg(not(feature = "embedded-model"))]
fn embedded_model() -> Result<Cow<'static, [u8]>, CliError> {
    Err(CliError::Usage(
        "this build has no embedded model (feature `embedded-model` is off): pass --model PATH"
            .into(),
    ))
}

/// `--scoring` of the commands that estimate an essential matrix.
#[derive(clap::ValueEnum, serde::Serialize, Clone, Copy, Debug, Default, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub(super) enum ScoringArg {
    /// MSAC: a hard threshold.
    #[default]
    Msac,
    /// MAGSAC++: the noise scale marginalised up to the threshold.
    Magsac,
}

impl From<ScoringArg> for liftfeat::geometry::Scoring {
    fn from(s: ScoringArg) -> Self {
        match s {
            ScoringArg::Msac => Self::Msac,
            ScoringArg::Magsac => Self::MagsacPlusPlus,
        }
    }
}

/// A finite, positive pixel threshold.
pub(super) fn parse_pixels(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(v) => Err(format!(
            "the threshold must be a positive number of pixels, found {v}"
        )),
        Err(e) => Err(format!("`{s}`: {e}")),
    }
}

/// "42 keypoints", "kept 4096 of 5210 keypoints (top-k)", or
/// "0 keypoints (uniform image)".
fn keypoint_count(f: &Features) -> String {
    if f.truncated() {
        format!("kept {} of {} keypoints (top-k)", f.len(), f.detected())
    } else if let Some(reason) = f.empty_reason() {
        format!("0 keypoints ({reason})")
    } else {
        format!("{} keypoints", f.len())
    }
}

/// `d` in milliseconds.
fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * MS_PER_S
}
