//! # liftfeat
//!
//! LiftFeat local features (Liu et al., "LiftFeat: 3D Geometry-Aware Local
//! Feature Matching", ICRA 2025) on CPU: the network runs on tract, the
//! post-processing is the allocation-free `liftfeat-core`.
//!
//! ```
//! use liftfeat::{Extractor, ExtractConfig, Image, Matcher, MatchOptions, Model, ModelConfig, PixelFormat};
//! # fn main() -> liftfeat::Result<()> {
//! // Two views of a blocky texture, the second shifted 5 px to the left
//! // (`Image::open` reads PNG, JPEG and PNM files).
//! let (w, h) = (96, 64);
//! let px = |x: usize, y: usize| ((x / 4 * 73_856_093 ^ y / 4 * 19_349_663) >> 7) as u8;
//! let a = Image::from_raw((0..w * h).map(|i| px(i % w + 8, i / w)).collect(), w, h, PixelFormat::Gray8)?;
//! let b = Image::from_raw((0..w * h).map(|i| px(i % w + 13, i / w)).collect(), w, h, PixelFormat::Gray8)?;
//! // The built-in model; its input is the image size padded to multiples of 32.
//! let model = Model::embedded(ModelConfig::for_image(w, h))?;
//! let mut extractor = Extractor::new(model, ExtractConfig::new().with_top_k(Some(4096)))?;
//! let (fa, fb) = (extractor.extract(&a)?, extractor.extract(&b)?);
//! let matches = Matcher::new(MatchOptions::new())?.match_features(&fa, &fb)?;
//! assert!(!matches.is_empty());
//! # Ok(()) }
//! ```
//!
//! | module | what it does |
//! |---|---|
//! | [`error`] | the one [`Error`] type |
//! | [`image`], [`image_view`], [`to_view`] | decoding with a size limit; borrowed gray / RGB / RGBA buffers |
//! | [`preprocess`] | gray conversion, padding, resize mode (MODEL.md §1) |
//! | [`model`] | tract: load, pin the input size, check shapes, optimise, run; finds the natively run parts in the graph and runs tract around them |
//! | `native` | the network on liftfeat's own kernels: the stem, stages 4-5 and the fusion, the normal, keypoint and descriptor heads on SIMD 3x3 convolutions, the lifting on dense-layer tiles (AVX-512F, AVX2 + FMA, NEON) |
//! | `postprocess` | calls into `liftfeat-core`: detection, sampling, quantization |
//! | [`extract`], [`features`] | the pipeline and its output |
//! | [`matcher`] | mutual nearest neighbours on f32 or int8 descriptors |
//! | [`geometry`] | robust homography, essential matrix + relative pose, fundamental matrix; rigid transforms and trajectory alignment (ATE, RPE) |
//! | `eval` (feature `eval`) | benchmark layouts (HPatches, pose pairs, KITTI poses) and their metrics |
//! | [`vo`] | frame-to-frame visual odometry (essential matrix, chained poses) |
//! | `colmap` (feature `colmap`) | writes features, matches and two-view geometries into a COLMAP database |
//! | [`board`] | per-board runtime defaults (`boards/*.toml`): threads, core pinning, input size, top-k, tract settings |
//!
//! # Threads
//! [`Model`] and [`Extractor`] are `Send` but not shared: each runs one frame
//! at a time through `&mut self`. Supported, and tested bit for bit against
//! a sequential run (`tests/tests/integration/concurrency.rs`):
//! - one [`Extractor`] per thread with a model from [`Model::fork`] (shares
//!   the optimised network read-only through an `Arc`; no re-loading);
//! - one [`Extractor`] per thread with its own [`Model::from_bytes`] /
//!   `Model::embedded` (independent copies; costs a load per thread).
//!
//! Sharing one [`Extractor`] or [`Model`] between threads needs a lock
//! (`Mutex<Extractor>`): frames then run one after another. A [`Matcher`]
//! holds scratch memory and is likewise one per thread.
//!
//! # Degenerate images
//! [`Extractor::extract`] gives a defined result for every image it accepts:
//! - uniform (every gray value equal): no keypoints,
//!   [`Features::empty_reason`] = [`EmptyReason::UniformImage`], network not run;
//! - a side below [`MIN_IMAGE_SIDE`] (8 px): no keypoints, [`EmptyReason::TooSmall`];
//! - small (8 to 31 px) or extreme aspect ratios (e.g. 4096 x 8): padded to
//!   multiples of 32 as the reference does, keypoints only inside the image;
//! - no score above the threshold (e.g. pure noise at a high threshold):
//!   [`EmptyReason::NoneAboveThreshold`];
//! - empty or too large: [`Error::EmptyImage`], [`Error::ImageTooLarge`].
//!
//! # Features
//! - `embedded-model`: compiles the trained models into the library, fp32
//!   and int8 (`Model::embedded`, `Model::embedded_with_precision`,
//!   `EMBEDDED_MODEL`, `EMBEDDED_INT8_MODEL`).
//! - `eval`: the `eval` module, readers of the benchmark layouts (HPatches,
//!   pose pairs, KITTI poses) and their metrics; off for library users who
//!   only extract and match.
//! - `colmap`: the `colmap` module, a writer of COLMAP databases (bundles
//!   SQLite through rusqlite).
//! - `cli` (default): the `liftfeat` command-line tool (enables `eval` and
//!   `colmap`).
#![deny(missing_docs)]

pub mod board;
#[cfg(feature = "colmap")]
pub mod colmap;
#[cfg(feature = "embedded-model")]
mod embedded;
pub mod error;
#[cfg(feature = "eval")]
pub mod eval;
pub mod extract;
pub mod features;
pub mod geometry;
pub mod image;
pub mod image_view;
pub mod isa;
pub mod matcher;
pub mod model;
mod native;
mod postprocess;
pub mod preprocess;
pub mod to_view;
pub mod vo;

/// The Rust example of the repository's README, run as a doc test so that
/// it cannot drift from the library.
#[cfg(doctest)]
#[doc = include_str!("../../README.md")]
struct ReadmeDoctests;

pub use board::{install_host_tract_settings, BoardError, BoardProfile, HostCpu};
#[cfg(feature = "embedded-model")]
pub use embedded::{
    embedded_model, verify_embedded_model, EMBEDDED_INT8_MODEL, EMBEDDED_INT8_MODEL_SHA256,
    EMBEDDED_MODEL, EMBEDDED_MODEL_SHA256,
};
pub use error::{Error, Result};
pub use extract::{ExtractConfig, Extractor, StageTimings, MIN_IMAGE_SIDE};
pub use features::{EmptyReason, Features};
pub use geometry::{
    align_matches, align_points, aligned_pairs, estimate_fundamental, estimate_homography,
    estimate_pose, matched_points, refine_homography_by_alignment, AlignConfig,
    FundamentalEstimate, HomographyEstimate, Intrinsics, Mat3, Point2, PoseEstimate, RobustConfig,
};
pub use image::{Image, DEFAULT_MAX_PIXELS};
pub use image_view::{ImageView, PixelFormat};
pub use liftfeat_core::detect::{
    PeakTies, SubPixel, DEFAULT_NMS_RADIUS, DEFAULT_THRESHOLD, USER_BORDER,
};
pub use liftfeat_core::quant;
pub use liftfeat_core::sample::Interpolation;
pub use liftfeat_core::view::GridSize;
pub use liftfeat_core::{Keypoint, DESCRIPTOR_DIM, NORMAL_CHANNELS};
pub use matcher::{Match, MatchOptions, Matcher, Matches, Precision, MIN_ROWS_PER_THREAD};
pub use model::{LoadTimings, Model, ModelConfig, ModelPrecision, PartTimings, UnknownPrecision};
pub use preprocess::{scaled_to_longest_side, ResizeMode};
pub use to_view::ToImageView;
