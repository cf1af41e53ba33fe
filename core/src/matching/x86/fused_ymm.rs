//! The row and column bests of a tile of `i32` scores that are still in
//! 256-bit registers, for kernels that fuse the bests into their tile.
//!
//! A score that beats neither its row's second best nor its column's best
//! changes nothing (a row's best is never below its second best), and once
//! a few panels have passed almost every tile holds only such scores. So a
//! quick test comes first: per vector of eight scores about one `vpmaxsd`
//! for the rows, one for the columns and a `vpcmpgtd` each. Only the parts
//! that fail it are updated, exactly as the portable update would:
//! a column vector in registers (the lowest row among equal greatest
//! scores, and only a strictly greater score replaces the stored best), a
//! row one score at a time in ascending columns ([`RowBest::offer`]).
#![allow(unsafe_code)]

use core::arch::x86_64::{
    __m256i, _mm256_blendv_epi8, _mm256_cmpeq_epi32, _mm256_cmpgt_epi32, _mm256_loadu_si256,
    _mm256_max_epi32, _mm256_or_si256, _mm256_set1_epi32, _mm256_setzero_si256,
    _mm256_storeu_si256, _mm256_testz_si256,
};

use crate::matching::kernel::{PanelCols, RowBest};

/// 32-bit lanes per 256-bit vector.
pub(super) const LANES: usize = 8;
/// Most vectors per tile row.
const MAX_NV: usize = crate::matching::kernel::MAX_COL_TILE / LANES;

/// Offers the tile `s` of rows `i0..i0 + R` (row `r`, columns
/// `cols.j0 + 8 v..` in `s[r][v]`) to the row bests `rows` and the column
/// bests `cols`. Returns `false`, doing nothing, unless `cols` is a full
/// panel of `8 NV` columns; the caller then stores the tile and uses the
/// portable update.
///
/// # Safety
/// Only to be inlined into a function compiled with AVX2, on a CPU that has it.
#[inline(always)]
pub(super) unsafe fn offer<const R: usize, const NV: usize>(
    s: &[[__m256i; NV]; R],
    rows: &mut [RowBest<i32>; R],
    cols: &mut PanelCols<'_>,
    i0: usize,
) -> bool {
    if cols.best.len() != NV * LANES || cols.idx.len() != NV * LANES || R == 0 || NV > MAX_NV {
        return false;
    }
    let zero = _mm256_setzero_si256();
    let mut beats = zero;
    let mut col_top = [zero; NV];
    let mut col_old = [zero; NV];
    let mut col_gt = [zero; NV];
    for (v, best) in cols.best.chunks_exact(LANES).enumerate().take(NV) {
        let mut top = s[0][v];
        for srow in s.iter().skip(1) {
            top = _mm256_max_epi32(top, srow[v]);
        }
        // SAFETY: `best` is 8 readable words (a full chunk); the load has no
        // alignment requirement.
        let old = _mm256_loadu_si256(best.as_ptr().cast());
        let gt = _mm256_cmpgt_epi32(top, old);
        (col_top[v], col_old[v], col_gt[v]) = (top, old, gt);
        beats = _mm256_or_si256(beats, gt);
    }
    let mut row_gt = [zero; R];
    for ((srow, row), gt) in s.iter().zip(rows.iter()).zip(row_gt.iter_mut()) {
        let mut top = srow[0];
        for &x in srow.iter().skip(1) {
            top = _mm256_max_epi32(top, x);
        }
        *gt = _mm256_cmpgt_epi32(top, _mm256_set1_epi32(row.second));
        beats = _mm256_or_si256(beats, *gt);
    }
    if _mm256_testz_si256(beats, beats) != 0 {
        return true;
    }
    let j0 = cols.j0;
    for (v, (best, idx)) in cols
        .best
        .chunks_exact_mut(LANES)
        .zip(cols.idx.chunks_exact_mut(LANES))
        .enumerate()
        .take(NV)
    {
        let gt = col_gt[v];
        if _mm256_testz_si256(gt, gt) != 0 {
            continue;
        }
        let top = col_top[v];
        // The lowest row holding `top`: rows descending, each one that
        // holds it overwriting the later ones.
        let mut row = zero;
        for (r, srow) in s.iter().enumerate().rev() {
            let at = _mm256_set1_epi32((i0 + r) as i32);
            row = _mm256_blendv_epi8(row, at, _mm256_cmpeq_epi32(srow[v], top));
        }
        // SAFETY: `best` and `idx` are 8 words each (full chunks); the
        // loads and stores have no alignment requirement.
        let old_idx = _mm256_loadu_si256(idx.as_ptr().cast());
        _mm256_storeu_si256(best.as_mut_ptr().cast(), _mm256_max_epi32(col_old[v], top));
        _mm256_storeu_si256(
            idx.as_mut_ptr().cast(),
            _mm256_blendv_epi8(old_idx, row, gt),
        );
    }
    let mut scores = [0i32; LANES * MAX_NV];
    for ((srow, row), gt) in s.iter().zip(rows.iter_mut()).zip(row_gt.iter()) {
        if _mm256_testz_si256(*gt, *gt) != 0 {
            continue;
        }
        for (&x, out) in srow.iter().zip(scores.chunks_exact_mut(LANES)) {
            // SAFETY: `out` is 8 writable words; the store has no alignment
            // requirement.
            _mm256_storeu_si256(out.as_mut_ptr().cast(), x);
        }
        for (c, &x) in scores.iter().enumerate().take(NV * LANES) {
            row.offer(x, (j0 + c) as u32);
        }
    }
    true
}
