//! The sweep for dimensions whose panel does not fit the register-tiled
//! sweep of [`super::tiled`] (f32 `dim > 64`, int8 `dim > 128`), and the
//! workspace reset every sweep starts from.
//!
//! `b` is cut into column blocks that stay in cache while every row of `a`
//! passes over them, in register tiles of `ROW_TILE x COL_TILE` pairs. Each
//! row keeps its best and second-best score and the index of its best, each
//! column its best score and the row that gave it. Rows and columns are
//! visited in ascending order and only a strictly greater score replaces a
//! best, so ties keep the lowest index.

use super::kernel::{Kernel, RowBest, NO_MATCH};
use super::workspace::Split;
use crate::DESCRIPTOR_DIM;

/// Rows of `a` per register tile.
const ROW_TILE: usize = 1;
/// Columns of `b` per register tile.
const COL_TILE: usize = 1;

/// Scores of tiles of pairs; `D` is the dimension, or 0 for "only known at run time".
struct Pairs<'d, K: Kernel, const D: usize> {
    a: &'d [K::Elem],
    b: &'d [K::Elem],
    dim: usize,
}

impl<K: Kernel, const D: usize> Pairs<'_, K, D> {
    /// Scores of rows `i0..i0 + R` against columns `j0..j0 + C`.
    #[inline(always)]
    fn tile<const R: usize, const C: usize>(&self, i0: usize, j0: usize) -> [[K::Score; C]; R] {
        let dim = self.dim;
        let a = &self.a[i0 * dim..(i0 + R) * dim];
        let b = &self.b[j0 * dim..(j0 + C) * dim];
        let mut out = [[K::WORST; C]; R];
        for (orow, ar) in out.iter_mut().zip(a.chunks_exact(dim)) {
            for (o, bc) in orow.iter_mut().zip(b.chunks_exact(dim)) {
                *o = match (<&[K::Elem; D]>::try_from(ar), <&[K::Elem; D]>::try_from(bc)) {
                    (Ok(x), Ok(y)) if D > 0 => K::dot_fixed(x, y),
                    _ => K::dot(ar, bc),
                };
            }
        }
        out
    }
}

/// Resets `ws` to "no candidate yet" for every row and column.
pub(crate) fn reset<K: Kernel>(ws: &mut Split<'_>) {
    let worst = K::to_word(K::WORST);
    ws.row_best.fill(worst);
    ws.row_second.fill(worst);
    ws.row_idx.fill(NO_MATCH);
    ws.col_best.fill(worst);
    ws.col_idx.fill(NO_MATCH);
}

/// Offers all of `S = A B^T` of `a` (`n x dim`) against `b` (`m x dim`) to
/// the bests in `ws` (already [`reset`]), `n` and `m` being the lengths of
/// the workspace parts, one pair at a time in column blocks.
pub(crate) fn blocked<K: Kernel>(a: &[K::Elem], b: &[K::Elem], dim: usize, ws: &mut Split<'_>) {
    if dim == DESCRIPTOR_DIM {
        blocks::<K, DESCRIPTOR_DIM>(&Pairs { a, b, dim }, ws);
    } else {
        blocks::<K, 0>(&Pairs { a, b, dim }, ws);
    }
}

/// The column-block loop.
#[inline(always)]
fn blocks<K: Kernel, const D: usize>(p: &Pairs<'_, K, D>, ws: &mut Split<'_>) {
    let n = ws.row_best.len();
    let m = ws.col_best.len();
    let bytes_per_col = p.dim * core::mem::size_of::<K::Elem>();
    let block = (K::BLOCK_BYTES / bytes_per_col.max(1)).max(COL_TILE);
    let mut jb = 0;
    while jb < m {
        let je = (jb + block).min(m);
        let mut i = 0;
        while i + ROW_TILE <= n {
            rows::<K, D, ROW_TILE>(p, i, jb, je, ws);
            i += ROW_TILE;
        }
        while i < n {
            rows::<K, D, 1>(p, i, jb, je, ws);
            i += 1;
        }
        jb = je;
    }
}

/// Rows `i0..i0 + R` against columns `jb..je`.
#[inline(always)]
fn rows<K: Kernel, const D: usize, const R: usize>(
    p: &Pairs<'_, K, D>,
    i0: usize,
    jb: usize,
    je: usize,
    ws: &mut Split<'_>,
) {
    let mut rows = [RowBest {
        best: K::WORST,
        second: K::WORST,
        idx: NO_MATCH,
    }; R];
    for (r, row) in rows.iter_mut().enumerate() {
        row.best = K::from_word(ws.row_best[i0 + r]);
        row.second = K::from_word(ws.row_second[i0 + r]);
        row.idx = ws.row_idx[i0 + r];
    }
    let mut j = jb;
    while j + COL_TILE <= je {
        let s = p.tile::<R, COL_TILE>(i0, j);
        offer_tile::<K, R, COL_TILE>(&s, &mut rows, i0, j, ws);
        j += COL_TILE;
    }
    while j < je {
        let s = p.tile::<R, 1>(i0, j);
        offer_tile::<K, R, 1>(&s, &mut rows, i0, j, ws);
        j += 1;
    }
    for (r, row) in rows.iter().enumerate() {
        ws.row_best[i0 + r] = K::to_word(row.best);
        ws.row_second[i0 + r] = K::to_word(row.second);
        ws.row_idx[i0 + r] = row.idx;
    }
}

/// Offers an `R x C` tile of scores at `(i0, j0)` to the row and column bests,
/// rows ascending, then columns ascending.
#[inline(always)]
fn offer_tile<K: Kernel, const R: usize, const C: usize>(
    s: &[[K::Score; C]; R],
    rows: &mut [RowBest<K::Score>; R],
    i0: usize,
    j0: usize,
    ws: &mut Split<'_>,
) {
    for (r, (row, srow)) in rows.iter_mut().zip(s).enumerate() {
        for (c, &v) in srow.iter().enumerate() {
            let j = j0 + c;
            row.offer(v, j as u32);
            if v > K::from_word(ws.col_best[j]) {
                ws.col_best[j] = K::to_word(v);
                ws.col_idx[j] = (i0 + r) as u32;
            }
        }
    }
}
