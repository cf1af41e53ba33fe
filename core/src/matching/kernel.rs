//! The interface every matching kernel implements ([`Kernel`]), the packed
//! panel layout it works on, and the running row and column bests it feeds.
//!
//! This is the bottom of the matching layer: it imports no other matching
//! module. The sweeps ([`super::tiled`], [`super::sweep`]) are generic over
//! [`Kernel`]; the portable kernels ([`super::kernel_i8`],
//! [`super::kernel_f32`]) and the architecture kernels implement it.

/// Index stored for "no candidate yet".
pub(crate) const NO_MATCH: u32 = u32::MAX;
/// Most word groups per column (f32: `dim <= 64`, int8: `dim <= 128`).
pub(crate) const PANEL_GROUPS: usize = 64;
/// Most columns per panel any kernel uses.
pub(crate) const MAX_COL_TILE: usize = 32;

/// One packed row of `a`.
pub(crate) type RowWords = [u32; PANEL_GROUPS];

/// Inside an `impl Kernel` block: the score half of [`Kernel`] (element
/// and score types, `WORST`, `UNIT`, `BLOCK_BYTES` and the word
/// conversions) taken from the kernel `$base`, for a variant that differs
/// from it only in packing, tiles, dot products or column update.
#[allow(unused_macros)] // Only the architecture kernels use it.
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
    };
}
#[allow(unused_imports)]
pub(crate) use scores_of;

/// Inside an `impl Kernel` block: `$base`'s two scalar dot products.
#[allow(unused_macros)] // Only the architecture kernels use it.
macro_rules! dots_of {
    ($base:ty) => {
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
#[allow(unused_imports)]
pub(crate) use dots_of;

/// Inside an `impl Kernel` block: `$base`'s panel packing (`K_PER_WORD`,
/// `pack`, `pack_row`), for a variant that keeps its word layout.
#[allow(unused_macros)] // Only the architecture kernels use it.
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
#[allow(unused_imports)]
pub(crate) use packing_of;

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
    /// Scores rows `i0..i0 + R` (packed in `a`) against one packed panel
    /// and offers them to the row bests `rows` and the column bests `cols`,
    /// as [`offer_tile`] does; kernels may fuse the two, keeping the scores
    /// in registers.
    #[inline(always)]
    fn sweep_panel<const R: usize, const C: usize>(
        a: &[RowWords; R],
        groups: usize,
        panel: &[u32],
        rows: &mut [RowBest<Self::Score>; R],
        cols: PanelCols<'_>,
        i0: usize,
    ) where
        Self: Sized,
    {
        let s = Self::tile::<R, C>(a, groups, panel);
        offer_tile::<Self, R, C>(&s, rows, cols, i0);
    }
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
        offer_rows::<Self, R, C>(s, best, idx, i0);
    }
}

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

/// The column bests of one panel: columns `j0..j0 + best.len()`, at most
/// the tile's `C` (fewer in the last, partial panel of a block).
pub(crate) struct PanelCols<'w> {
    /// The panel's first column.
    pub(crate) j0: usize,
    /// Best score of each valid column, as a word.
    pub(crate) best: &'w mut [u32],
    /// Row of each best.
    pub(crate) idx: &'w mut [u32],
}

/// Offers an `R x C` tile of scores of rows `i0..` against `cols` to the
/// row bests `rows` (columns ascending) and to the column bests (rows
/// ascending); scores of columns past the valid ones are ignored.
#[inline(always)]
pub(crate) fn offer_tile<K: Kernel, const R: usize, const C: usize>(
    s: &[[K::Score; C]; R],
    rows: &mut [RowBest<K::Score>; R],
    cols: PanelCols<'_>,
    i0: usize,
) {
    let valid = cols.best.len().min(C);
    for (row, srow) in rows.iter_mut().zip(s.iter()) {
        let second = row.second;
        // Almost every tile is rejected here, by one vector compare.
        if srow.iter().fold(false, |any, &v| any | (v > second)) {
            for (c, &v) in srow.iter().enumerate().take(valid) {
                row.offer(v, (cols.j0 + c) as u32);
            }
        }
    }
    match (
        <&mut [u32; C]>::try_from(&mut *cols.best),
        <&mut [u32; C]>::try_from(&mut *cols.idx),
    ) {
        (Ok(cb), Ok(ci)) => K::offer_tile_cols::<R, C>(s, cb, ci, i0),
        _ => {
            // The last, partial panel.
            for (r, srow) in s.iter().enumerate() {
                offer_cols::<K>(srow, cols.best, cols.idx, i0 + r);
            }
        }
    }
}

/// Offers rows `i0..i0 + R` of a tile, in that order, to the bests of its
/// `C` columns: the portable [`Kernel::offer_tile_cols`].
#[inline(always)]
pub(crate) fn offer_rows<K: Kernel, const R: usize, const C: usize>(
    s: &[[K::Score; C]; R],
    best: &mut [u32; C],
    idx: &mut [u32; C],
    i0: usize,
) {
    for (r, srow) in s.iter().enumerate() {
        offer_cols::<K>(srow, best, idx, i0 + r);
    }
}

/// Offers row `i`'s scores to the column bests (branch-free, so it vectorises).
#[inline(always)]
pub(crate) fn offer_cols<K: Kernel>(s: &[K::Score], best: &mut [u32], idx: &mut [u32], i: usize) {
    for ((&v, b), x) in s.iter().zip(best.iter_mut()).zip(idx.iter_mut()) {
        let better = v > K::from_word(*b);
        *b = if better { K::to_word(v) } else { *b };
        *x = if better { i as u32 } else { *x };
    }
}
