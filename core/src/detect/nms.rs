//! Non-maximum suppression, threshold, border margin and sub-pixel
//! refinement over one cell row of the ring.

use super::config::{PeakTies, SubPixel};
use super::ring::{pixel_score, Ring, PIXELS_PER_CELL};
use super::sink::Sink;
use super::source::LogitSource;
use crate::view::GridSize;
use crate::{Keypoint, CELL};

/// Largest sub-pixel offset from the peak pixel: the vertex of a parabola
/// through a maximum and its two neighbours lies within half a pixel.
const MAX_OFFSET: f32 = 0.5;

/// What one emitted cell row needs to know about the image.
pub(super) struct NmsParams {
    /// Padded image size in pixels (the NMS window is clipped to it).
    pub(super) image: GridSize,
    /// Original image size in pixels (keypoints outside are dropped).
    pub(super) valid: GridSize,
    /// Half-size of the NMS window.
    pub(super) radius: usize,
    /// Half-size of the neighbourhood kept in the ring (NMS and refinement).
    pub(super) window: usize,
    /// Scores must be strictly greater than this.
    pub(super) threshold: f32,
    /// Keypoints closer than this to the valid image's border are dropped.
    pub(super) border: usize,
    /// Sub-pixel refinement of each kept peak.
    pub(super) subpixel: SubPixel,
    /// Pixels that tie with their window's maximum.
    pub(super) ties: PeakTies,
}

impl NmsParams {
    /// Whether pixel `(y, x)` lies at least `border` pixels inside the valid image.
    #[inline]
    fn inside_margin(&self, y: usize, x: usize) -> bool {
        let b = self.border;
        y >= b && x >= b && y + b < self.valid.height && x + b < self.valid.width
    }
}

/// Sends every keypoint of cell row `cy` to `sink`, row-major.
pub(super) fn emit_row<S: LogitSource, K: Sink>(
    ring: &Ring<'_>,
    src: &S,
    cy: usize,
    p: &NmsParams,
    sink: &mut K,
) {
    let slot = ring.slot(cy);
    // Cell columns that reach into the valid region.
    let cols = p.valid.width.div_ceil(CELL);
    let rows = CELL.min(p.valid.height - cy * CELL);
    for py in 0..rows {
        let y = cy * CELL + py;
        for cx in 0..cols {
            if slot.cell_max(cx) <= p.threshold {
                continue;
            }
            let x0 = cx * CELL;
            let mut above = above_mask(slot.pixel_row(py, cx), p.threshold);
            if p.valid.width - x0 < CELL {
                above &= (1u8 << (p.valid.width - x0)) - 1;
            }
            while above != 0 {
                let px = above.trailing_zeros() as usize;
                above &= above - 1;
                let x = x0 + px;
                let score = slot.score(py * CELL + px, cx);
                if p.inside_margin(y, x) && is_local_max(ring, y, x, score, p) {
                    let (dx, dy) = match p.subpixel {
                        SubPixel::Off => (0.0, 0.0),
                        SubPixel::Quadratic => quadratic_offset(ring, src, y, x, score, p),
                    };
                    sink.push(Keypoint {
                        x: x as f32 + dx,
                        y: y as f32 + dy,
                        score,
                    });
                }
            }
        }
    }
}

/// The pixel-row masks below are `u8`.
const _: () = assert!(CELL <= u8::BITS as usize);

/// Bit `i` set when `row[i] > threshold` (a row of 8 scores).
#[inline]
fn above_mask(row: &[f32], threshold: f32) -> u8 {
    row.iter()
        .enumerate()
        .fold(0u8, |bits, (i, &s)| bits | (u8::from(s > threshold) << i))
}

/// True when no pixel of the clipped window around `(y, x)` exceeds `score`
/// (with [`PeakTies::First`], nor equals it earlier in row-major order).
/// Whole cells whose maximum cannot beat `score` are not read.
fn is_local_max(ring: &Ring<'_>, y: usize, x: usize, score: f32, p: &NmsParams) -> bool {
    let first = p.ties == PeakTies::First;
    let y_lo = y.saturating_sub(p.radius);
    let y_hi = (y + p.radius).min(p.image.height - 1);
    let x_lo = x.saturating_sub(p.radius);
    let x_hi = (x + p.radius).min(p.image.width - 1);
    for cy in y_lo / CELL..=y_hi / CELL {
        let slot = ring.slot(cy);
        let row_lo = y_lo.max(cy * CELL) - cy * CELL;
        let row_hi = y_hi.min(cy * CELL + CELL - 1) - cy * CELL;
        for cx in x_lo / CELL..=x_hi / CELL {
            let cell_max = slot.cell_max(cx);
            if cell_max < score || (cell_max == score && !first) {
                continue;
            }
            let col_lo = x_lo.max(cx * CELL) - cx * CELL;
            let col_hi = x_hi.min(cx * CELL + CELL - 1) - cx * CELL;
            for py in row_lo..=row_hi {
                let row = &slot.pixel_row(py, cx)[col_lo..=col_hi];
                if row.iter().any(|&s| s > score) {
                    return false;
                }
                if first {
                    let ny = cy * CELL + py;
                    let earlier = |i: usize| (ny, cx * CELL + col_lo + i) < (y, x);
                    if row
                        .iter()
                        .enumerate()
                        .any(|(i, &s)| s == score && earlier(i))
                    {
                        return false;
                    }
                }
            }
        }
    }
    true
}

/// Score of pixel `(y, x)` of the padded image, from the ring, or from the
/// logits when the ring skipped its cell (every score of a skipped cell is
/// far below the threshold but not zero).
fn score_at<S: LogitSource>(ring: &Ring<'_>, src: &S, y: usize, x: usize) -> f32 {
    let (cy, cx) = (y / CELL, x / CELL);
    let c = (y % CELL) * CELL + x % CELL;
    debug_assert!(c < PIXELS_PER_CELL);
    let slot = ring.slot(cy);
    if slot.cell_max(cx) > 0.0 {
        slot.score(c, cx)
    } else {
        pixel_score(src, cy, cx, c)
    }
}

/// Vertex of the parabola through `(-1, before)`, `(0, peak)`, `(1, after)`,
/// clamped to [`MAX_OFFSET`]; 0 when the three are level.
#[inline]
fn vertex(before: f32, peak: f32, after: f32) -> f32 {
    let curvature = before - 2.0 * peak + after;
    if curvature.is_nan() || curvature >= 0.0 {
        return 0.0;
    }
    (0.5 * (before - after) / curvature).clamp(-MAX_OFFSET, MAX_OFFSET)
}

/// Sub-pixel offset `(dx, dy)` of the peak at `(y, x)`: a parabola along each
/// axis through the peak and its two neighbours. An axis whose neighbour
/// lies outside the padded image keeps offset 0.
fn quadratic_offset<S: LogitSource>(
    ring: &Ring<'_>,
    src: &S,
    y: usize,
    x: usize,
    peak: f32,
    p: &NmsParams,
) -> (f32, f32) {
    let dx = if x >= 1 && x + 1 < p.image.width {
        vertex(
            score_at(ring, src, y, x - 1),
            peak,
            score_at(ring, src, y, x + 1),
        )
    } else {
        0.0
    };
    let dy = if y >= 1 && y + 1 < p.image.height {
        vertex(
            score_at(ring, src, y - 1, x),
            peak,
            score_at(ring, src, y + 1, x),
        )
    } else {
        0.0
    };
    (dx, dy)
}
