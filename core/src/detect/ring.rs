//! The scratch buffer: a ring of cell rows of scores, and the fused per-cell
//! softmax that fills it.
//!
//! Layout: `rows` slots, each `Wc` cells of 64 scores (`[cx][c]`, channel
//! `c` is pixel `(c / 8, c % 8)` of its cell) then `Wc` per-cell maxima; then
//! [`TEMP_ROWS`] rows of `Wc` floats used while filling a row. A cell whose
//! maximum is stored as 0 is never read: it holds no score above the
//! threshold (see [`Ring::fill_row`]), so it can neither be a keypoint nor
//! suppress one.

use super::source::LogitSource;
use crate::{math, CELL};

/// Independent running maxima per cell, so the maximum is no serial chain.
const MAX_LANES: usize = 4;
/// Pixel channels per cell (channel 64, "no keypoint", is not stored).
pub(super) const PIXELS_PER_CELL: usize = CELL * CELL;
/// Floats one cell column takes in one ring slot: 64 scores + the cell maximum.
const FLOATS_PER_CELL: usize = PIXELS_PER_CELL + 1;
/// Per-row temporaries: max pixel logit, finiteness probe, sum lower bound,
/// dequantized channel row.
const TEMP_ROWS: usize = 4;
/// Index of the "no keypoint" channel.
const DUSTBIN: usize = PIXELS_PER_CELL;
/// A cell is skipped when its exact best score is provably at most
/// `threshold / SKIP_MARGIN`. The computed score then is at most
/// `threshold / 1.25 * (1 + 5e-3)` (micromath's `exp` is within 2.4e-3
/// relative, once in the numerator and once in the sum; f32 rounding adds
/// about 1e-5), far below the threshold.
const SKIP_MARGIN: f32 = 1.25;
/// Below this threshold nothing is skipped, so that the argument above never
/// involves subnormal scores, where `exp` approximations lose accuracy.
const MIN_SKIP_THRESHOLD: f32 = 1e-30;
/// `exp(x) >= (1 + x / n)^n` for `x >= -n`; `n = 2^LOWER_BOUND_SQUARINGS`.
const LOWER_BOUND_SQUARINGS: u32 = 5;

/// Number of cell rows the ring holds for `radius`: the row being emitted and
/// `ceil(radius / 8)` rows on each side, but never more than the grid has.
pub(super) fn ring_rows(cell_rows: usize, radius: usize) -> usize {
    let reach = radius.div_ceil(CELL);
    reach.saturating_mul(2).saturating_add(1).min(cell_rows)
}

/// Scratch floats for a grid `cell_rows x cell_cols` and `radius`
/// (saturating, so an absurd size asks for more than any buffer holds).
pub(super) fn scratch_floats(cell_rows: usize, cell_cols: usize, radius: usize) -> usize {
    ring_rows(cell_rows, radius)
        .saturating_mul(FLOATS_PER_CELL)
        .saturating_add(TEMP_ROWS)
        .saturating_mul(cell_cols)
}

/// A lower bound of `exp(x)`, cheap and branch-free: `max(0, 1 + x/n)^n`.
/// It is exact at 0, increasing, and below `exp` everywhere (NaN gives 0).
#[inline]
fn exp_lower_bound(x: f32) -> f32 {
    const N: f32 = (1u32 << LOWER_BOUND_SQUARINGS) as f32;
    let mut y = (1.0 + x * (1.0 / N)).max(0.0);
    for _ in 0..LOWER_BOUND_SQUARINGS {
        y *= y;
    }
    y
}

/// 0 (or -0) for finite `l`, NaN for NaN or infinity: a sum of probes is 0
/// exactly when every term was finite.
#[inline]
fn finite_probe(l: f32) -> f32 {
    l * 0.0
}

/// Score of pixel channel `c` of cell `(cy, cx)`, computed from the logits
/// exactly as [`Ring::fill_row`] computes it, for cells the ring skipped.
/// 0 when any logit of the cell is not finite, as in the ring.
pub(super) fn pixel_score<S: LogitSource>(src: &S, cy: usize, cx: usize, c: usize) -> f32 {
    let mut m = f32::NEG_INFINITY;
    let mut probe = 0.0;
    for ch in 0..=DUSTBIN {
        let l = src.logit(ch, cy, cx);
        m = m.max(l);
        probe += finite_probe(l);
    }
    if probe != 0.0 {
        return 0.0;
    }
    let mut sum = 0.0;
    for ch in 0..=DUSTBIN {
        sum += math::exp(src.logit(ch, cy, cx) - m);
    }
    math::exp(src.logit(c, cy, cx) - m) * (1.0 / sum)
}

/// The ring over the caller's scratch.
pub(super) struct Ring<'s> {
    buf: &'s mut [f32],
    rows: usize,
    cols: usize,
}

/// One slot of the ring, borrowed for reading.
#[derive(Clone, Copy)]
pub(super) struct Slot<'r> {
    scores: &'r [f32],
    maxima: &'r [f32],
}

impl<'r> Slot<'r> {
    /// Score of channel `c` of cell column `cx`.
    #[inline]
    pub(super) fn score(&self, c: usize, cx: usize) -> f32 {
        self.scores[cx * PIXELS_PER_CELL + c]
    }

    /// The 8 scores of pixel row `py` of cell column `cx`.
    #[inline]
    pub(super) fn pixel_row(&self, py: usize, cx: usize) -> &'r [f32] {
        let start = cx * PIXELS_PER_CELL + py * CELL;
        &self.scores[start..start + CELL]
    }

    /// Largest score of cell column `cx`, 0 for a skipped or non-finite cell.
    #[inline]
    pub(super) fn cell_max(&self, cx: usize) -> f32 {
        self.maxima[cx]
    }
}

impl<'s> Ring<'s> {
    /// Wraps `scratch`, which holds at least [`scratch_floats`] (checked by the caller).
    pub(super) fn new(scratch: &'s mut [f32], rows: usize, cols: usize) -> Self {
        Self {
            buf: scratch,
            rows,
            cols,
        }
    }

    #[inline]
    fn slot_len(&self) -> usize {
        FLOATS_PER_CELL * self.cols
    }

    /// The slot holding cell row `cy`, which must be in the ring.
    #[inline]
    pub(super) fn slot(&self, cy: usize) -> Slot<'_> {
        let start = (cy % self.rows) * self.slot_len();
        let slot = &self.buf[start..start + self.slot_len()];
        let (scores, maxima) = slot.split_at(PIXELS_PER_CELL * self.cols);
        Slot { scores, maxima }
    }

    /// Softmax of every cell of row `cy` into its slot.
    ///
    /// Per cell: `m` = max of the 65 logits, `e_c = exp(l_c - m)`, `sum` of
    /// `e_0..e_64` in channel order, score `e_c * (1 / sum)`. A cell with a
    /// non-finite logit gets all scores 0. A cell whose best score is
    /// provably at most `threshold / SKIP_MARGIN` is only marked (maximum 0),
    /// without any `exp`: its best score is `1 / sum_c exp(l_c - max pixel
    /// logit)`, and that sum is bounded below with [`exp_lower_bound`].
    pub(super) fn fill_row<S: LogitSource>(&mut self, src: &S, cy: usize, threshold: f32) {
        let cols = self.cols;
        let slot_start = (cy % self.rows) * self.slot_len();
        let (ring, temp) = self.buf.split_at_mut(self.rows * self.slot_len());
        let (pixel_max, temp) = temp.split_at_mut(cols);
        let (probe, temp) = temp.split_at_mut(cols);
        let (sum_low, temp) = temp.split_at_mut(cols);
        let row_buf = &mut temp[..cols];

        pixel_max.fill(f32::NEG_INFINITY);
        probe.fill(0.0);
        for c in 0..PIXELS_PER_CELL {
            let row = src.channel_row(c, cy, row_buf);
            for ((m, p), &l) in pixel_max.iter_mut().zip(probe.iter_mut()).zip(row) {
                *m = m.max(l);
                *p += finite_probe(l);
            }
        }
        for (p, &l) in probe.iter_mut().zip(src.channel_row(DUSTBIN, cy, row_buf)) {
            *p += finite_probe(l);
        }
        sum_low.fill(0.0);
        for c in 0..=DUSTBIN {
            let row = src.channel_row(c, cy, row_buf);
            for ((s, &m), &l) in sum_low.iter_mut().zip(pixel_max.iter()).zip(row) {
                *s += exp_lower_bound(l - m);
            }
        }

        // Skip when 1 / sum_low <= threshold / SKIP_MARGIN.
        let skip_sum = if threshold >= MIN_SKIP_THRESHOLD {
            SKIP_MARGIN / threshold
        } else {
            f32::INFINITY
        };
        let slot = &mut ring[slot_start..slot_start + FLOATS_PER_CELL * cols];
        let (scores, maxima) = slot.split_at_mut(PIXELS_PER_CELL * cols);
        for (cx, cell_max) in maxima.iter_mut().enumerate() {
            if probe[cx] != 0.0 || sum_low[cx] >= skip_sum {
                *cell_max = 0.0;
                continue;
            }
            let dustbin = src.logit(DUSTBIN, cy, cx);
            let m = pixel_max[cx].max(dustbin);
            let cell = &mut scores[cx * PIXELS_PER_CELL..(cx + 1) * PIXELS_PER_CELL];
            let mut sum = 0.0;
            for (c, e) in cell.iter_mut().enumerate() {
                *e = math::exp(src.logit(c, cy, cx) - m);
                sum += *e;
            }
            sum += math::exp(dustbin - m);
            let inv = 1.0 / sum;
            let mut lanes = [0.0f32; MAX_LANES];
            for chunk in cell.chunks_exact_mut(MAX_LANES) {
                for (p, lane) in chunk.iter_mut().zip(lanes.iter_mut()) {
                    *p *= inv;
                    *lane = lane.max(*p);
                }
            }
            let best = lanes.iter().fold(0.0f32, |a, &b| a.max(b));
            *cell_max = best;
        }
    }
}
