//! Bilinear x2 upsampling (align_corners=False) as the exporter writes it
//! (`tools/liftfeat/layers.py`, `upsample2x_separable`): along the columns,
//! then along the rows, output `2i` weighting its source samples `i - 1`
//! and `i` by 1/4 and 3/4, output `2i + 1` samples `i` and `i + 1` by 3/4
//! and 1/4, clamped at the edges. Same products and sums as the graph, so
//! the same values.

#![allow(unsafe_code)]

use std::ops::Range;

use super::conv3x3::Layout;

/// Weight of the nearer source sample.
const NEAR: f32 = 0.75;
/// Weight of the farther one.
const FAR: f32 = 0.25;
/// Upsampling factor.
pub(crate) const FACTOR: usize = 2;

/// Upsamples the source rows `rows` of `src` (laid out as `sl`, all its
/// channels) into output rows `2 rows.start .. 2 rows.end` of the same
/// channels of `dst` (`dl`, twice as wide; a band of rows may hold them).
///
/// # Safety
/// `dst` holds `dl` and those rows; no other thread writes them.
pub(crate) unsafe fn upsample(
    src: &[f32],
    sl: &Layout,
    dst: *mut f32,
    dl: &Layout,
    rows: Range<usize>,
) {
    let (h, w) = (sl.height, sl.width);
    debug_assert!(dl.width == FACTOR * w && rows.end <= h);
    if rows.is_empty() || w == 0 {
        return;
    }
    // Three source rows upsampled along the columns: above, here, below.
    let mut wide = [
        vec![0.0; FACTOR * w],
        vec![0.0; FACTOR * w],
        vec![0.0; FACTOR * w],
    ];
    for c in 0..sl.channels {
        let row = |y: usize| {
            let at = sl.index(c, y as isize, 0);
            &src[at..at + w]
        };
        widen(row(rows.start.saturating_sub(1)), &mut wide[0]);
        widen(row(rows.start), &mut wide[1]);
        for y in rows.clone() {
            widen(row((y + 1).min(h - 1)), &mut wide[2]);
            let [above, here, below] = &wide;
            let even = std::slice::from_raw_parts_mut(
                dst.add(dl.index(c, (FACTOR * y) as isize, 0)),
                dl.width,
            );
            for ((o, a), m) in even.iter_mut().zip(above).zip(here) {
                *o = FAR * a + NEAR * m;
            }
            let odd = std::slice::from_raw_parts_mut(
                dst.add(dl.index(c, (FACTOR * y + 1) as isize, 0)),
                dl.width,
            );
            for ((o, m), b) in odd.iter_mut().zip(here).zip(below) {
                *o = NEAR * m + FAR * b;
            }
            wide.rotate_left(1);
        }
    }
}

/// One row upsampled along its columns into `out` (twice as long).
fn widen(row: &[f32], out: &mut [f32]) {
    let w = row.len();
    for (x, pair) in out.chunks_exact_mut(FACTOR).enumerate() {
        let before = row[x.saturating_sub(1)];
        let after = row[(x + 1).min(w - 1)];
        pair[0] = FAR * before + NEAR * row[x];
        pair[1] = NEAR * row[x] + FAR * after;
    }
}
