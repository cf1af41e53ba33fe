//! # liftfeat-core
//!
//! `no_std`, allocation-free post-processing for the LiftFeat local feature
//! network (Liu et al., ICRA 2025). Every function writes into buffers the
//! caller owns; nothing here touches a heap.
//!
//! The layers, in dependency order:
//!
//! | module | what it does |
//! |---|---|
//! | [`error`] | small `Copy` error types |
//! | [`math`] | `exp`/`sqrt`: exact with `std`, micromath without |
//! | [`view`] | validated views over the network outputs (logits, descriptor map, normal map) |
//! | [`detect`] | fused softmax + depth-to-space + 5x5 NMS + threshold + mask + top-k |
//! | [`sample`] | bicubic / bilinear sampling of descriptors and normals at keypoints |
//! | [`quant`] | int8 quantization of unit descriptors |
//! | [`matching`] | mutual nearest neighbour matching on f32 and int8 descriptors |
//! | [`backend`] | the trait a model runner implements, and the pipeline over it |
//! | `draw` | keypoints and matches on an embedded-graphics `DrawTarget` (feature `draw`) |
//!
//! Features: `std` (exact math, `std::error::Error`), `defmt` (formatting on
//! targets), `draw` (embedded-graphics). None is on by default.
//!
//! Keypoints from the keypoint logits of one 8 x 8 cell, into a caller-owned
//! buffer (the runtime crate feeds the network's outputs the same way):
//!
//! ```
//! use liftfeat_core::detect::{detect, scratch_len, DetectConfig, DetectMode};
//! use liftfeat_core::view::{GridSize, Logits, LogitsView};
//! use liftfeat_core::{Keypoint, KEYPOINT_CHANNELS};
//!
//! let mut logits = [0.0f32; KEYPOINT_CHANNELS];
//! logits[3 * 8 + 5] = 10.0; // pixel (x 5, y 3) stands out
//! let cells = GridSize::new(1, 1);
//! let view = Logits::F32(LogitsView::new(&logits, cells).unwrap());
//! let cfg = DetectConfig::new().with_mode(DetectMode::TopK(8));
//! let mut scratch = [0.0f32; 256];
//! assert!(scratch.len() >= scratch_len(cells, &cfg));
//! let mut out = [Keypoint::default(); 8];
//! let n = detect(&view, GridSize::new(8, 8), &cfg, &mut scratch, &mut out).unwrap();
//! assert_eq!((n, out[0].x, out[0].y), (1, 5.0, 3.0));
//! ```
#![no_std]
#![deny(missing_docs)]
#![cfg_attr(docsrs, feature(doc_cfg))]

#[cfg(feature = "std")]
extern crate std;

pub mod backend;
pub mod detect;
#[cfg(feature = "draw")]
pub mod draw;
pub mod error;
pub mod matching;
pub mod math;
pub mod quant;
pub mod sample;
pub mod view;

pub use error::Error;

/// Side of the square cell that one logit column covers (the network's stride).
pub const CELL: usize = 8;
/// Number of keypoint logit channels per cell: 64 pixel positions + "no keypoint".
pub const KEYPOINT_CHANNELS: usize = CELL * CELL + 1;
/// Descriptor length of the released LiftFeat model.
pub const DESCRIPTOR_DIM: usize = 64;
/// Number of channels of the normal map.
pub const NORMAL_CHANNELS: usize = 3;
/// The network input must be a multiple of this in each dimension (5 poolings).
pub const INPUT_MULTIPLE: usize = 32;

/// A detected keypoint in pixels of the (padded) network input.
///
/// The detector yields integer-valued coordinates; other producers (a resize
/// mode, a user) may pass fractional ones to the samplers.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Keypoint {
    /// Column, in pixels.
    pub x: f32,
    /// Row, in pixels.
    pub y: f32,
    /// Softmax probability of this pixel, in `(0, 1]`.
    pub score: f32,
}
