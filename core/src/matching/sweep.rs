//! The one-pass sweep over `S = A B^T` shared by both kernels.
//!
//! Dimensions whose panel fits go to the register-tiled sweep in
//! [`super::tiled`]. For the others (f32 `dim > 64`, int8 `dim > 128`), `b`
//! is cut into column blocks that stay in cache while every row of `a`
//! passes over them, in register tiles of `ROW_TILE x COL_TILE` pairs. Each
//! row keeps its best and second-best score and the index of its best, each
//! column its best score and the row that gave it. Rows and columns are
//! visited in ascending order and only a strictly greater score replaces a
//! best, so ties keep the lowest index.

use super::tiled::{self, RowWords};
use super::workspace::Split;
use crate::DESCRIPTOR_DIM;

// Only the run-time dispatched x86 kernels (avx2_x86, avx_f32_x86) use these two.
/// Inside an `impl Kernel` block: the score half of [`Kernel`] (element
/// and score types, `WORST`, `UNIT`, `BLOCK_BYTES`, the word conversions and
/// the scalar dot products) taken from the kernel `$base`, for a SIMD
/// variant that differs from it only in packing, tiles and column update.
#[cfg(all(
    target_arch = "x86_64",
    any(not(target_feature = "avx"), not(target_feature = "avx2"))
))]
macro_rules! scores_of {
    ($base:ty) => {
        type Elem = <$base as Kernel>::Elem;
        type Score = <$base as Kernel>::Score;
        const WORST: Self::Score = <$base as Kernel>::WORST;
        const UNIT: f32 = <$base as Kernel>::UNIT;
        const BLOCK_BYTES: usize = <$base as Kernel>::BLOCK_BYTES;

        #[inline(always)]
        fn to_word(s: Self::Score) -> u32 {
            <$base as Kernel>::to_word(s)
        }

        #[inline(always)]
        fn from_word(w: u32) -> Self::Score {
            <$base as Kernel>::from_word(w)
        }

        #[inline(always)]
        fn score_f32(s: Self::Score) -> f32 {
            <$base as Kernel>::score_f32(s)
        }

        #[inline(always)]
        fn dot_fixed<const D: usize>(a: &[Self::Elem; D], b: &[Self::Elem; D]) -> Self::Score {
            <$base as Kernel>::dot_fixed(a, b)
        }

        #[inline(always)]
        fn dot(a: &[Self::Elem], b: &[Self::Elem]) -> Self::Score {
            <$base as Kernel>::dot(a, b)
        }
    };
}
#[cfg(all(
    target_arch = "x86_64",
    any(not(target_feature = "avx"), not(target_feature = "avx2"))
))]
pub(super) use scores_of;

/// Inside an `impl Kernel` block: `$base`'s panel packing (`K_PER_WORD`,
/// `pack`, `pack_row`), for a variant that keeps its word layout.
#[cfg(all(
    target_arch = "x86_64",
    any(not(target_feature = "avx"), not(target_feature = "avx2"))
))]
macro_rules! packing_of {
    ($base:ty) => {
        const K_PER_WORD: usize = <$base as Kernel>::K_PER_WORD;

        #[inline(always)]
        fn pack(col: &[Self::Elem], g: usize) -> u32 {
            <$base as Kernel>::pack(col, g)
        }

        #[inline(always)]
        fn pack_row(row: &[Self::Elem], groups: usize, out: &mut RowWords) {
            <$base as Kernel>::pack_row(row, groups, out)
        }
    };
}
#[cfg(all(
    target_arch = "x86_64",
    any(not(target_feature = "avx"), not(target_feature = "avx2"))
))]
pub(super) use packing_of;

/// Index stored for "no candidate yet".
pub(crate) const NO_MATCH: u32 = u32::MAX;

/// One element type and its dot-product kernels.
pub(crate) trait Kernel {
    /// Descriptor component.
    type Elem: Copy;
    /// Dot product.
    type Score: Copy + PartialOrd;
    /// A score no candidate can lose to (never wins itself).
    const WORST: Self::Score;
    /// The score of two identical unit vectors, as f32.
    const UNIT: f32;
    /// Bytes of `b` per column block (kept in L2 while `a` streams past).
    const BLOCK_BYTES: usize;
    /// The score stored in a workspace word.
    fn to_word(s: Self::Score) -> u32;
    /// The score read back from a workspace word.
    fn from_word(w: u32) -> Self::Score;
    /// The score as f32 (in units of [`Self::UNIT`]).
    fn score_f32(s: Self::Score) -> f32;
    /// Dot product of two vectors of the compile-time length `D`.
    fn dot_fixed<const D: usize>(a: &[Self::Elem; D], b: &[Self::Elem; D]) -> Self::Score;
    /// Dot product of two vectors of equal runtime length.
    fn dot(a: &[Self::Elem], b: &[Self::Elem]) -> Self::Score;
    /// Components of one column packed into one panel word.
    const K_PER_WORD: usize;
    /// Panel words per column after the data words (e.g. an accumulator
    /// start value); [`Self::pack`] is asked for them too.
    const EXTRA_GROUPS: usize = 0;
    /// Panel word `g` of column `col` (components `g * K_PER_WORD..`, zero past the end).
    fn pack(col: &[Self::Elem], g: usize) -> u32;
    /// Packs a whole row (`groups` words of [`Self::pack`]) into `out`.
    #[inline(always)]
    fn pack_row(row: &[Self::Elem], groups: usize, out: &mut RowWords) {
        for (g, w) in out.iter_mut().enumerate().take(groups) {
            *w = Self::pack(row, g);
        }
    }
    /// Scores of `R` packed rows against a packed panel of `C` columns
    /// (`panel[g * C + c]`), over `groups` word groups.
    fn tile<const R: usize, const C: usize>(
        a: &[RowWords; R],
        groups: usize,
        panel: &[u32],
    ) -> [[Self::Score; C]; R];
    /// [`tiled::sweep`] with this kernel's register tile.
    fn sweep_tiled(a: &[Self::Elem], b: &[Self::Elem], dim: usize, ws: &mut Split<'_>);
    /// Offers a tile's scores of rows `i0..i0 + R` (in that order) to the
    /// bests of its `C` columns; kernels may vectorise it.
    #[inline(always)]
    fn offer_tile_cols<const R: usize, const C: usize>(
        s: &[[Self::Score; C]; R],
        best: &mut [u32; C],
        idx: &mut [u32; C],
        i0: usize,
    ) where
        Self: Sized,
    {
        tiled::offer_rows::<Self, R, C>(s, best, idx, i0);
    }
}

/// Rows of `a` per register tile.
const ROW_TILE: usize = 1;
/// Columns of `b` per register tile.
const COL_TILE: usize = 1;

/// Running best of one row.
#[derive(Clone, Copy)]
pub(crate) struct RowBest<S> {
    /// Best score so far.
    pub(crate) best: S,
    /// Second-best score so far (ties with `best` count).
    pub(crate) second: S,
    /// Column of `best`.
    pub(crate) idx: u32,
}

impl<S: Copy + PartialOrd> RowBest<S> {
    /// Offers score `s` of column `j`; columns come in ascending order.
    #[inline(always)]
    pub(crate) fn offer(&mut self, s: S, j: u32) {
        if s > self.best {
            self.second = self.best;
            self.best = s;
            self.idx = j;
        } else if s > self.second {
            self.second = s;
        }
    }
}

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

/// Fills `ws` with the row and column bests of `a` (`n x dim`) against `b`
/// (`m x dim`), `n` and `m` being the lengths of the workspace parts.
pub(crate) fn sweep<K: Kernel>(a: &[K::Elem], b: &[K::Elem], dim: usize, ws: &mut Split<'_>) {
    let worst = K::to_word(K::WORST);
    ws.row_best.fill(worst);
    ws.row_second.fill(worst);
    ws.row_idx.fill(NO_MATCH);
    ws.col_best.fill(worst);
    ws.col_idx.fill(NO_MATCH);
    if tiled::fits::<K>(dim) {
        K::sweep_tiled(a, b, dim, ws);
    } else if dim == DESCRIPTOR_DIM {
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
