//! Keypoint detection: the reference post-processing (MODEL.md §5.1-5.5)
//! fused into one pass over the cell rows.
//!
//! Per cell: 65-way softmax (max-subtracted, [`math::exp`](crate::math::exp)),
//! channel 64 ("no keypoint") dropped, channel `c` placed at pixel
//! `(8 cy + c / 8, 8 cx + c % 8)`. A pixel is a keypoint when its score equals
//! the maximum of its `(2r + 1) x (2r + 1)` window (clipped at the border of
//! the padded image; equal neighbours both survive) **and** is strictly above
//! the threshold, and it lies inside the original image (`valid`).
//!
//! No full-resolution heatmap exists: the caller's scratch holds a ring of
//! `2 ceil(r / 8) + 1` cell rows of scores (24.9 floats per pixel column for
//! `r <= 8`), see [`scratch_len`].
//!
//! A cell with any non-finite logit (NaN, infinity, or int8 logits whose
//! dequantized value overflows) scores 0 at all its 64 pixels.
//!
//! ```
//! use liftfeat_core::detect::{detect, scratch_len, DetectConfig, DetectMode};
//! use liftfeat_core::view::{GridSize, Logits, LogitsView};
//! use liftfeat_core::{Keypoint, KEYPOINT_CHANNELS};
//!
//! // One cell; pixel channel 9 (y 1, x 1) is far above the others.
//! let mut k = [0.0f32; KEYPOINT_CHANNELS];
//! k[9] = 10.0;
//! let cells = GridSize::new(1, 1);
//! let logits = Logits::F32(LogitsView::new(&k, cells).unwrap());
//! let cfg = DetectConfig::new().with_mode(DetectMode::TopK(4));
//! let mut scratch = [0.0f32; 256];
//! assert!(scratch.len() >= scratch_len(cells, &cfg));
//! let mut out = [Keypoint::default(); 4];
//! let n = detect(&logits, GridSize::new(8, 8), &cfg, &mut scratch, &mut out).unwrap();
//! assert_eq!(n, 1);
//! assert_eq!((out[0].x, out[0].y), (1.0, 1.0));
//! ```

mod config;
mod nms;
mod ring;
mod sink;
mod source;

pub use config::{
    DetectConfig, DetectMode, PeakTies, SubPixel, DEFAULT_NMS_RADIUS, DEFAULT_THRESHOLD,
    MAX_NMS_RADIUS, REFERENCE_TOP_K, USER_BORDER,
};

use crate::error::{CapacityError, Error, ShapeError};
use crate::view::{GridSize, Logits};
use crate::{Keypoint, CELL};
use nms::{emit_row, NmsParams};
use ring::Ring;
use sink::{AllSink, Sink, TopKSink};
use source::{F32Source, LogitSource};

/// Largest image side in pixels: coordinates up to 2^24 are exact in f32.
pub const MAX_IMAGE_SIDE: usize = 1 << 24;

/// Scratch length, in f32, that [`detect`] needs for a grid of `cells` and
/// `cfg.nms_radius`: `(min(2 ceil(r / 8) + 1, height) * 65 + 4) * width`. It grows
/// with the width only (and with the radius), never with the height.
pub fn scratch_len(cells: GridSize, cfg: &DetectConfig) -> usize {
    ring::scratch_floats(cells.height, cells.width, cfg.window_radius())
}

/// Detects keypoints in `logits` (`65 x Hc x Wc`), writing them to `out`.
///
/// `valid` is the original (unpadded) image size in pixels; keypoints with
/// `x >= valid.width` or `y >= valid.height` are dropped, but padding pixels
/// still take part in NMS, as in the reference. Keypoints closer than
/// `cfg.border` pixels to the valid image's border are dropped too, after
/// NMS. Coordinates are whole
/// pixels, or refined below a pixel with [`SubPixel::Quadratic`]; scores
/// are softmax probabilities of the peak pixel.
///
/// - [`DetectMode::Parity`]: every keypoint, row-major (y, then x).
/// - [`DetectMode::TopK`]`(k)`: the `k` best, score descending, ties by
///   position (row, then column) ascending (fewer if fewer pass the
///   threshold).
///
/// Returns the number of keypoints written to the front of `out`.
///
/// # Errors
/// - [`Error::Config`] if `cfg` does not [validate](DetectConfig::validate).
/// - [`Error::Shape`] if `valid` is larger than the padded image
///   (`8 * cells`), or a padded side exceeds [`MAX_IMAGE_SIDE`].
/// - [`Error::Capacity`] if `scratch` is shorter than [`scratch_len`], if in
///   top-k mode `out` holds fewer than `k`, or if in parity mode there are
///   more keypoints than `out` holds: then `needed` is the exact count and
///   `out` holds the first ones.
pub fn detect(
    logits: &Logits<'_>,
    valid: GridSize,
    cfg: &DetectConfig,
    scratch: &mut [f32],
    out: &mut [Keypoint],
) -> Result<usize, Error> {
    cfg.validate()?;
    let cells = logits.cells();
    let image = padded_size(cells)?;
    check_valid(
        "valid height (<= 8 * cell rows)",
        valid.height,
        image.height,
    )?;
    check_valid(
        "valid width (<= 8 * cell columns)",
        valid.width,
        image.width,
    )?;
    let needed = scratch_len(cells, cfg);
    if scratch.len() < needed {
        return Err(CapacityError {
            what: "detect scratch",
            needed,
            capacity: scratch.len(),
        }
        .into());
    }
    let params = NmsParams {
        image,
        valid,
        radius: cfg.nms_radius,
        window: cfg.window_radius(),
        threshold: cfg.threshold,
        border: cfg.border,
        subpixel: cfg.subpixel,
        ties: cfg.ties,
    };
    match cfg.mode {
        DetectMode::Parity => {
            let capacity = out.len();
            let mut sink = AllSink::new(out);
            run(logits, &params, scratch, &mut sink);
            if sink.count > capacity {
                return Err(CapacityError {
                    what: "keypoints",
                    needed: sink.count,
                    capacity,
                }
                .into());
            }
            Ok(sink.count)
        }
        DetectMode::TopK(k) => {
            let capacity = out.len();
            let heap = out.get_mut(..k).ok_or(CapacityError {
                what: "keypoints (top-k)",
                needed: k,
                capacity,
            })?;
            let mut sink = TopKSink::new(heap);
            run(logits, &params, scratch, &mut sink);
            Ok(sink.finish())
        }
    }
}

/// Padded image size in pixels, checked against [`MAX_IMAGE_SIDE`].
fn padded_size(cells: GridSize) -> Result<GridSize, ShapeError> {
    let side = |what, n: usize| {
        n.checked_mul(CELL)
            .filter(|&px| px <= MAX_IMAGE_SIDE)
            .ok_or(ShapeError {
                what,
                expected: MAX_IMAGE_SIDE / CELL,
                actual: n,
            })
    };
    Ok(GridSize::new(
        side("keypoint logits cell rows (<= 2^21)", cells.height)?,
        side("keypoint logits cell columns (<= 2^21)", cells.width)?,
    ))
}

fn check_valid(what: &'static str, valid: usize, padded: usize) -> Result<(), ShapeError> {
    if valid > padded {
        return Err(ShapeError {
            what,
            expected: padded,
            actual: valid,
        });
    }
    Ok(())
}

/// Dispatches on the logits type; both use the same kernel.
fn run<K: Sink>(logits: &Logits<'_>, params: &NmsParams, scratch: &mut [f32], sink: &mut K) {
    match logits {
        Logits::F32(view) => decode(&F32Source::new(view), params, scratch, sink),
        Logits::Int8(view) => decode(view, params, scratch, sink),
    }
}

/// The fused pass: fill cell row `j`, then emit row `j - reach` once all the
/// rows its windows touch are in the ring.
fn decode<S: LogitSource, K: Sink>(src: &S, params: &NmsParams, scratch: &mut [f32], sink: &mut K) {
    if params.valid.height == 0 || params.valid.width == 0 {
        return;
    }
    let cells = src.cells();
    let reach = params.window.div_ceil(CELL);
    let rows = ring::ring_rows(cells.height, params.window);
    let mut ring = Ring::new(scratch, rows, cells.width);
    let last_row = params.valid.height.div_ceil(CELL);
    for j in 0..last_row + reach {
        if j < cells.height {
            ring.fill_row(src, j, params.threshold);
        }
        if let Some(e) = j.checked_sub(reach).filter(|&e| e < last_row) {
            emit_row(&ring, src, e, params, sink);
        }
    }
}
