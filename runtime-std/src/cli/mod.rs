//! Argument parsing and the shared pieces of the subcommands.

mod activity;
mod bench_cmd;
mod board_args;
mod colmap_cmd;
mod compile_cmd;
mod eval_cmd;
mod extract_batch;
mod extract_cmd;
mod extractors;
mod framebuffer;
mod image_files;
mod match_cmd;
mod match_fundamental;
mod match_homography;
mod npz;
mod output;
mod paths;
mod picture;
mod plot;
mod trust;
mod vo_cmd;

use std::borrow::Cow;
use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::{Args, Parser, Subcommand};
use liftfeat::{
    BoardError, BoardProfile, Error, ExtractConfig, Extractor, Features, Image, MatchOptions,
    Matcher, Model, ModelConfig, ModelPrecision, Precision, ResizeMode, DEFAULT_MAX_PIXELS,
};

/// Keypoints kept per image unless `--top-k` says otherwise (the paper's evaluations).
const DEFAULT_TOP_K: usize = 4096;
/// Largest `--min-side` and `--max-side`, pixels: a sanity bound;
/// `--max-pixels` still applies to the scaled image.
const MAX_SIDE_FLAG: i64 = 16_384;
/// Default `--max-side`: images with a longer side are scaled down to it.
/// Measured with `match --homography` on a 4000 x 3000 bilinear upscale of
/// tests/data/vo/rendered/000000.png against itself shifted by (37, 23) px
/// (release build, x86_64 with AVX-512, one thread), inliers / corner error
/// / time / peak memory: 1024: 769 / 1.9 px / 2.1 s / 0.3 GB; 1200: 1330 /
/// 0.3 px / 2.2 s / 0.4 GB; 1600: 1826 / 0.6 px / 4.6 s / 0.5 GB; 2048:
/// 1917 / 0.2 px / 5.9 s / 0.6 GB; full size: 1823 / 0.3 px / 27.9 s /
/// 1.7 GB. 1600 keeps the inliers of the full size at a sixth of its time.
pub(super) const DEFAULT_MAX_SIDE: usize = 1600;
/// Default `--max-pixels`: 8192 x 6144 (50 megapixels).
const DEFAULT_DECODE_MAX_PIXELS: usize = 8192 * 6144;
/// Largest network input, in pixels: at about 250 bytes per input pixel
/// (BENCHMARKS.md, peak memory) 4096 x 4096 peaks near 4 GiB.
const MAX_NETWORK_PIXELS: usize = DEFAULT_MAX_PIXELS;
/// Milliseconds per second, for printing durations.
const MS_PER_S: f64 = 1e3;

/// LiftFeat local features and matching.
///
/// Images larger than `--max-side` (default 1600) are scaled down for the
/// network, smaller ones up with `--min-side`; keypoints are always in
/// original pixels. Progress goes to stderr only when it is a terminal:
/// `vo`, `eval`, `bench` and `colmap` show a bar, `extract` and `match` a
/// spinner that says what runs.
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
    /// Extract the features of one image, or with --out-dir of many.
    Extract(extract_cmd::ExtractArgs),
    /// Median per-stage timings on a synthetic image pair.
    Bench(bench_cmd::BenchArgs),
    /// Benchmarks in the standard layouts: HPatches homographies, pose pairs.
    Eval(eval_cmd::EvalArgs),
    /// Frame-to-frame visual odometry over a folder of frames.
    Vo(vo_cmd::VoArgs),
    /// Compile a model for one input size, for graphs the native kernels do
    /// not take (tract's typed plan; `--model` loads it faster than their ONNX).
    Compile(compile_cmd::CompileArgs),
    /// Write the features and verified matches of a folder of images into a
    /// COLMAP database, for `colmap mapper` or `pycolmap.incremental_mapping`.
    Colmap(colmap_cmd::ColmapArgs),
}

/// How the network is loaded and run: every subcommand takes these.
#[derive(Args, Debug, Clone)]
pub struct ModelArgs {
    /// ONNX model (or one compiled by `liftfeat compile`) to use instead of
    /// the embedded default.
    #[arg(long, value_name = "PATH")]
    model: Option<PathBuf>,
    /// Threads for the network's matrix products; more than the cores
    /// available are clamped to them, with a note [default: 1, or the board's].
    #[arg(long)]
    threads: Option<usize>,
    /// Board profile (boards/NAME.toml): its threads, core pinning, largest
    /// network input and top-k; explicit flags win.
    #[arg(long, value_name = "NAME")]
    board: Option<String>,
    /// Cores to pin the board's threads to, e.g. 4-7 or 0,2; `none`: no pinning.
    #[arg(long, value_name = "LIST", requires = "board", value_parser = board_args::parse_cores)]
    cores: Option<board_args::CoreList>,
    /// Network weights: `fp32`, or `int8`, the quantised model (int8
    /// convolutions, any size; models/MODEL.md gives its accuracy and
    /// BENCHMARKS.md its speed) [default: fp32, or the board's].
    #[arg(long, value_enum, conflicts_with = "model")]
    precision: Option<PrecisionArg>,
    /// Leave the network's first stages to tract instead of liftfeat's
    /// SIMD kernels (the native stem; same outputs up to rounding).
    #[arg(long)]
    no_native_stem: bool,
    /// Leave the network's stages 4-5 and fusion to tract instead of
    /// liftfeat's SIMD kernels (same outputs up to rounding; implied by
    /// `--no-native-stem` and `--no-native-normals`).
    #[arg(long)]
    no_native_fusion: bool,
    /// Leave the network's normal head to tract instead of liftfeat's SIMD
    /// kernels (the native normal head; same outputs up to rounding).
    #[arg(long)]
    no_native_normals: bool,
    /// Leave the network's keypoint and descriptor heads to tract instead
    /// of liftfeat's SIMD kernels (same outputs up to rounding; implied by
    /// `--no-native-normals`).
    #[arg(long)]
    no_native_heads: bool,
    /// Leave the network's lifting (3D-GFL) to tract instead of liftfeat's
    /// kernels (same outputs up to rounding; implied by
    /// `--no-native-heads`).
    #[arg(long)]
    no_native_lifting: bool,
    /// The board profile in force, set by `apply_board`.
    #[arg(skip)]
    profile: Option<BoardProfile>,
}

/// Options of the subcommands that detect keypoints in images (all but
/// `compile`).
#[derive(Args, Debug, Clone)]
pub struct CommonArgs {
    #[command(flatten)]
    net: ModelArgs,
    /// Keypoints kept per image, best first, with sub-pixel positions and
    /// none within 4 px of the image border; 0 runs the reference pipeline:
    /// every keypoint above the threshold in row-major order, whole pixels,
    /// border included, no default `--max-side` [default: 4096, or the
    /// board's].
    #[arg(long)]
    top_k: Option<usize>,
    /// Detection threshold on the keypoint score, in [0, 1).
    #[arg(long, default_value_t = liftfeat::DEFAULT_THRESHOLD, value_parser = parse_threshold)]
    threshold: f32,
    /// Largest image decoded, in pixels: a safety limit checked from the
    /// file's header before decoding (the default accepts a 48-megapixel
    /// photo; decoding may take up to 8 bytes per pixel).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_DECODE_MAX_PIXELS, value_parser = parse_max_pixels)]
    max_pixels: usize,
    /// Scale smaller images up (bilinear) so their longest side is at least
    /// N pixels; keypoints stay in original pixels. Small images (the
    /// 256-px pairs of the model card) give more, and better placed,
    /// keypoints at 512 (runtime-std/models/MODEL.md).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=MAX_SIDE_FLAG))]
    min_side: Option<u32>,
    /// Scale larger images down (bilinear) so their longest side is at most
    /// N pixels; keypoints stay in original pixels; 0 runs every image at its
    /// own size. Off in parity mode (`--top-k 0`) and for `eval` unless given
    /// (the MegaDepth-1500 protocol uses 1200) [default: 1600].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(0..=MAX_SIDE_FLAG))]
    max_side: Option<u32>,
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
    command.setup()?;
    match command {
        Command::Match(a) => match_cmd::run(&a),
        Command::Extract(a) => extract_cmd::run(&a),
        Command::Bench(a) => bench_cmd::run(&a),
        Command::Eval(a) => eval_cmd::run(&a),
        Command::Vo(a) => vo_cmd::run(&a),
        Command::Compile(a) => compile_cmd::run(&a),
        Command::Colmap(a) => colmap_cmd::run(&a),
    }
}

impl Command {
    /// Checks the size flags, installs the board profile (or the host's
    /// settings) and notes clamped threads.
    fn setup(&mut self) -> Result<(), CliError> {
        let common = match self {
            Command::Match(a) => &mut a.common,
            Command::Extract(a) => &mut a.common,
            Command::Bench(a) => &mut a.common,
            Command::Eval(a) => eval_cmd::common_mut(a),
            Command::Vo(a) => &mut a.common,
            Command::Colmap(a) => &mut a.common,
            Command::Compile(a) => {
                a.net.apply_board(None)?;
                a.net.note_thread_clamp();
                return Ok(());
            }
        };
        common.check_sides()?;
        let top_k = common.top_k;
        common.net.apply_board(top_k)?;
        common.net.note_thread_clamp();
        Ok(())
    }
}

impl ModelArgs {
    /// The ONNX bytes: `--model` or the embedded default.
    ///
    /// # Errors
    /// The library's read errors, with the export command for a PyTorch
    /// checkpoint.
    fn model_bytes(&self) -> Result<Cow<'static, [u8]>, CliError> {
        match &self.model {
            Some(path) => {
                let bytes = liftfeat::model::integrity::read_verified(path)?;
                liftfeat::model::checkpoint::refuse_checkpoint(
                    &path.display().to_string(),
                    &bytes,
                )?;
                Ok(Cow::Owned(bytes))
            }
            None => embedded_model(self.precision()),
        }
    }

    /// Whether the network comes from the binary (no `--model`).
    fn model_is_embedded(&self) -> bool {
        self.model.is_none()
    }

    /// The embedded weights in force: `--precision`, else the board's, else fp32.
    fn precision(&self) -> ModelPrecision {
        match (self.precision, &self.profile) {
            (Some(p), _) => p.into(),
            (None, Some(profile)) => profile.model,
            (None, None) => ModelPrecision::Fp32,
        }
    }

    /// `config` with the `--no-native-*` choices.
    fn with_native_choices(&self, config: ModelConfig) -> ModelConfig {
        config
            .with_native_stem(!self.no_native_stem)
            .with_native_normals(!self.no_native_normals)
            .with_native_heads(!self.no_native_heads)
            .with_native_lifting(!self.no_native_lifting)
            .with_native_fusion(!self.no_native_fusion)
    }
}

impl CommonArgs {
    /// The ONNX bytes: `--model` or the embedded default.
    fn model_bytes(&self) -> Result<Cow<'static, [u8]>, CliError> {
        self.net.model_bytes()
    }

    /// Threads of the network (see [`ModelArgs::threads`]).
    fn threads(&self) -> usize {
        self.net.threads()
    }

    /// `config` with the native-kernel choices.
    fn with_native_choices(&self, config: ModelConfig) -> ModelConfig {
        self.net.with_native_choices(config)
    }

    /// Refuses `--min-side` above an explicit `--max-side`.
    fn check_sides(&self) -> Result<(), CliError> {
        if let (Some(min), Some(max)) = (self.min_side, self.max_side.filter(|&m| m > 0)) {
            if min > max {
                return Err(CliError::Usage(format!(
                    "--min-side {min} is above --max-side {max}"
                )));
            }
        }
        Ok(())
    }

    /// The `--max-side` in force: the flag (0: none), else none in parity
    /// mode, else [`DEFAULT_MAX_SIDE`] (or `--min-side` when larger).
    fn max_side(&self) -> Option<usize> {
        match self.max_side {
            Some(0) => None,
            Some(n) => Some(n as usize),
            None if self.top_k().is_none() => None,
            None => Some(DEFAULT_MAX_SIDE.max(self.min_side.map_or(0, |m| m as usize))),
        }
    }

    /// `--max-side` only when given (the `eval` rule; 0: none).
    fn explicit_max_side(&self) -> Option<usize> {
        self.max_side.filter(|&n| n > 0).map(|n| n as usize)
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
    /// padded to multiples of 32, as the reference pads; scaled up first by
    /// `--min-side` or down by `--max-side` ([`Self::run_size`]); with
    /// `--board`, scaled down if larger than the board's input.
    ///
    /// # Errors
    /// As [`Self::run_size`].
    fn input_for(
        &self,
        width: usize,
        height: usize,
    ) -> Result<(ModelConfig, ResizeMode), CliError> {
        self.input_at(width, height, self.max_side())
    }

    /// [`Self::input_for`] with the longest side `max_side` instead of the
    /// `--max-side` in force (the evaluation commands' rule).
    ///
    /// # Errors
    /// As [`Self::run_size`].
    fn input_at(
        &self,
        width: usize,
        height: usize,
        max_side: Option<usize>,
    ) -> Result<(ModelConfig, ResizeMode), CliError> {
        let (w, h) = self.run_size(width, height, max_side)?;
        let (config, resize) = match &self.net.profile {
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

    /// The size a `width x height` image runs at: scaled down to
    /// `max_side` when longer, else scaled up by `--min-side` when shorter,
    /// else unchanged.
    ///
    /// # Errors
    /// [`CliError::Usage`] if the scaled image is above `--max-pixels`, or
    /// the network input above [`MAX_NETWORK_PIXELS`].
    fn run_size(
        &self,
        width: usize,
        height: usize,
        max_side: Option<usize>,
    ) -> Result<(usize, usize), CliError> {
        let (w, h) = match max_side {
            Some(side) if width.max(height) > side => {
                liftfeat::scaled_to_longest_side(width, height, side)
            }
            _ => self.upscaled(width, height)?,
        };
        if w.saturating_mul(h) > MAX_NETWORK_PIXELS {
            return Err(CliError::Usage(format!(
                "the network would run at {w}x{h}, above its limit of {MAX_NETWORK_PIXELS} \
                 pixels (about 4 GiB): lower --max-side (default {DEFAULT_MAX_SIDE})"
            )));
        }
        Ok((w, h))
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

    /// An extractor for images of `width x height` (see [`Self::input_for`]).
    fn extractor(&self, bytes: &[u8], width: usize, height: usize) -> Result<Extractor, CliError> {
        let (config, resize) = self.input_for(width, height)?;
        let model = Model::from_bytes(bytes, config)?;
        Ok(Extractor::new(
            model,
            self.extract_config().with_resize(resize),
        )?)
    }

    /// Reads an image with this command's pixel limit, naming `--max-pixels`
    /// when the image is above it.
    fn open(&self, path: &Path) -> Result<Image, CliError> {
        Image::open(path, self.max_pixels).map_err(|e| match e {
            Error::ImageTooLarge {
                width,
                height,
                limit,
            } => CliError::Usage(format!(
                "{} is {width}x{height}, more than --max-pixels {limit}: raise --max-pixels \
                 to accept it",
                path.display()
            )),
            other => other.into(),
        })
    }
}

/// A matcher for the `--int8-descriptors` flag, on `threads` threads.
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
fn embedded_model(precision: ModelPrecision) -> Result<Cow<'static, [u8]>, CliError> {
    Ok(Cow::Borrowed(liftfeat::embedded_model(precision)?))
}

#[cfg(not(feature = "embedded-model"))]
fn embedded_model(_: ModelPrecision) -> Result<Cow<'static, [u8]>, CliError> {
    Err(CliError::Usage(
        "this build has no embedded model (feature `embedded-model` is off): pass --model PATH"
            .into(),
    ))
}

/// `--precision`: the network's weights.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum PrecisionArg {
    /// The fp32 model.
    Fp32,
    /// The int8 quantised model.
    Int8,
}

impl From<PrecisionArg> for ModelPrecision {
    fn from(p: PrecisionArg) -> Self {
        match p {
            PrecisionArg::Fp32 => Self::Fp32,
            PrecisionArg::Int8 => Self::Int8,
        }
    }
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

/// `--threshold`: a finite number in `[0, 1)`.
fn parse_threshold(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if (0.0..1.0).contains(&v) => Ok(v),
        Ok(v) => Err(format!(
            "the threshold must be a number in [0, 1), found {v}"
        )),
        Err(e) => Err(format!("`{s}`: {e}")),
    }
}

/// `--max-pixels`: a whole number of at least 1.
fn parse_max_pixels(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(v) if v >= 1 => Ok(v),
        Ok(_) => Err("the limit must be at least 1 pixel".into()),
        Err(e) => Err(format!("`{s}`: {e}")),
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

/// Refuses a `width x height` size given by `flag` above `max_pixels`,
/// before anything of that size is allocated; `limit_flag` is the flag that
/// sets the limit, when there is one.
fn check_size_flag(
    flag: &str,
    (width, height): (usize, usize),
    max_pixels: usize,
    limit_flag: Option<&str>,
) -> Result<(), CliError> {
    match width.checked_mul(height) {
        Some(n) if n <= max_pixels => Ok(()),
        _ => Err(CliError::Usage(format!(
            "{flag} {width}x{height} is above the limit of {max_pixels} pixels{}",
            limit_flag.map_or(String::new(), |f| format!(" (raise {f} to accept it)"))
        ))),
    }
}

/// `d` in milliseconds.
fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * MS_PER_S
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The detection options of `liftfeat extract a.png EXTRA...`.
    fn extract_common(extra: &[&str]) -> CommonArgs {
        let mut args = vec!["liftfeat", "extract", "a.png"];
        args.extend_from_slice(extra);
        match Cli::try_parse_from(args).unwrap().command {
            Command::Extract(a) => a.common,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn large_images_are_scaled_down_by_default_but_not_in_parity_mode() {
        let default = extract_common(&[]);
        assert_eq!(default.max_side(), Some(DEFAULT_MAX_SIDE));
        assert_eq!(
            default.run_size(6000, 4000, default.max_side()).unwrap(),
            (1600, 1067)
        );
        assert_eq!(
            default.run_size(640, 480, default.max_side()).unwrap(),
            (640, 480)
        );
        assert_eq!(extract_common(&["--top-k", "0"]).max_side(), None);
        assert_eq!(extract_common(&["--max-side", "0"]).max_side(), None);
        assert_eq!(extract_common(&["--max-side", "900"]).max_side(), Some(900));
        assert_eq!(
            extract_common(&["--min-side", "2000"]).max_side(),
            Some(2000)
        );
        assert_eq!(
            extract_common(&["--max-side", "900"]).explicit_max_side(),
            Some(900)
        );
        assert_eq!(default.explicit_max_side(), None);
    }

    #[test]
    fn the_default_pixel_limit_accepts_a_phone_photo() {
        assert!(extract_common(&[]).max_pixels >= 8000 * 6000);
    }

    #[test]
    fn a_network_input_above_its_limit_is_refused() {
        let off = extract_common(&["--max-side", "0"]);
        let err = off
            .run_size(6000, 4000, off.max_side())
            .unwrap_err()
            .to_string();
        assert!(err.contains("lower --max-side"), "{err}");
    }
}
