//! The int8 register tile on x86-64 with AVX2 `vpmaddubsw` and 16-bit
//! accumulators, for descriptors whose norms bound every partial sum.
//!
//! `vpmaddubsw` multiplies unsigned by signed bytes and adds adjacent pairs
//! into `i16` lanes: 32 multiply-adds per instruction, twice `vpmaddwd`'s 16
//! (see [`super::i8_avx2_pmaddwd`]), and the bytes need no widening. A signed row
//! byte `x` enters as `|x|`, the panel byte `y` as `sign(x) * y`
//! (`vpabsb`, `vpsignb`), so each product is exactly `x * y`.
//!
//! The `i16` lanes are exact only if no partial sum leaves the `i16` range.
//! Every lane sums the products of a subset of components, and by
//! Cauchy-Schwarz `|sum over S of x y| <= |x| |y|`, so it suffices that
//! `max |a_i| * max |b_j| <= i16::MAX` (checked by [`within_i16`]) and that
//! `b` holds no `-128` (whose sign flip does not fit a byte). Quantized unit
//! descriptors (`crate::quant`, norm at most about 131) always pass; other
//! inputs go to the `i32` tiles. The scores are then the same exact dot
//! products as [`I8`]'s, widened to `i32` when the tile is stored.
//!
//! The whole tiled sweep is compiled inside one `#[target_feature]` entry
//! point ([`sweep`]); the kernel type [`Bytes`] is private to this module,
//! which is the soundness argument of every intrinsic call below.
#![allow(unsafe_code)]

use core::arch::x86_64::{
    _mm256_abs_epi8, _mm256_add_epi16, _mm256_add_epi32, _mm256_maddubs_epi16, _mm256_sign_epi8,
    _mm256_slli_epi32, _mm256_srai_epi32, _mm256_storeu_si256,
};

use super::cols;
use super::detect;
use super::lanes::{self, Lanes, Ymm};
use crate::matching::kernel::{self, Kernel};
use crate::matching::kernel::{RowWords, MAX_COL_TILE, PANEL_GROUPS};
use crate::matching::kernel_i8::I8;
use crate::matching::tiled;
use crate::matching::workspace::Split;

/// Components (bytes) per 32-bit word.
const BYTES: usize = 4;
/// 32-bit lanes per 256-bit vector.
const LANES: usize = 8;
/// Vectors per tile row.
const NV: usize = 2;
/// Rows per register tile (`ROW_TILE x NV` accumulator registers).
const ROW_TILE: usize = 4;
/// Columns per register tile.
const COL_TILE: usize = NV * LANES;
const _: () = assert!(COL_TILE <= MAX_COL_TILE);
/// Bits of one `i16` half of a 32-bit lane.
const HALF_BITS: i32 = 16;
/// The panel byte whose sign flip overflows.
const UNFLIPPABLE: i8 = i8::MIN;
/// Largest product of the squared norms that keeps every lane in `i16`.
const MAX_NORM_PRODUCT_SQ: u64 = (i16::MAX as u64) * (i16::MAX as u64);

/// Whether this CPU runs [`sweep`]: AVX2 (see [`detect::avx2`]).
fn available() -> bool {
    detect::avx2()
}

/// Largest squared norm of the `dim`-long rows of `x`, and whether any
/// component is `-128`.
fn max_norm_sq(x: &[i8], dim: usize) -> (u64, bool) {
    let mut max = 0u64;
    let mut unflippable = false;
    for row in x.chunks_exact(dim.max(1)) {
        let mut sq = 0u64;
        for &v in row {
            sq += u64::from(v.unsigned_abs()) * u64::from(v.unsigned_abs());
            unflippable |= v == UNFLIPPABLE;
        }
        max = max.max(sq);
    }
    (max, unflippable)
}

/// Whether every partial dot product of `a` (rows) and `b` (columns) fits
/// `i16` and `b` can be sign-flipped bytewise (see the module docs).
pub(crate) fn within_i16(a: &[i8], b: &[i8], dim: usize) -> bool {
    let (na, _) = max_norm_sq(a, dim);
    let (nb, unflippable) = max_norm_sq(b, dim);
    !unflippable && na.saturating_mul(nb) <= MAX_NORM_PRODUCT_SQ
}

/// Runs the 16-bit sweep if this CPU has AVX2, `dim` fits a panel and the
/// norms allow it; returns whether it ran.
pub(crate) fn try_sweep(a: &[i8], b: &[i8], dim: usize, ws: &mut Split<'_>) -> bool {
    if !available() || !tiled::fits::<Bytes>(dim) || !within_i16(a, b, dim) {
        return false;
    }
    // SAFETY: `available` has checked that the CPU executes AVX2
    // instructions, the feature `sweep` is compiled for.
    unsafe { sweep(a, b, dim, ws) };
    true
}

/// The tiled sweep compiled for AVX2.
///
/// # Safety
/// The CPU must support AVX2.
#[target_feature(enable = "avx2")]
unsafe fn sweep(a: &[i8], b: &[i8], dim: usize, ws: &mut Split<'_>) {
    tiled::sweep::<Bytes, ROW_TILE, COL_TILE>(a, b, dim, ws);
}

/// Four signed bytes as one little-endian word.
#[inline(always)]
fn word(bytes: [i8; BYTES]) -> u32 {
    u32::from_le_bytes(bytes.map(|v| v as u8))
}

/// The int8 kernel with byte words; scores are exact `i32` dot products, as
/// [`I8`]'s, for the inputs [`within_i16`] admits.
struct Bytes;

impl Kernel for Bytes {
    kernel::scores_of!(I8);
    kernel::dots_of!(I8);
    const K_PER_WORD: usize = BYTES;

    /// Components `4 g..4 g + 4` (zero past the end).
    #[inline(always)]
    fn pack(col: &[i8], g: usize) -> u32 {
        let at = |k: usize| col.get(BYTES * g + k).copied().unwrap_or(0);
        word([at(0), at(1), at(2), at(3)])
    }

    /// Whole quads branch-free; the tail and the padding as in [`Self::pack`].
    #[inline(always)]
    fn pack_row(row: &[i8], groups: usize, out: &mut RowWords) {
        let quads = row.chunks_exact(BYTES);
        let whole = quads.len();
        for (w, q) in out.iter_mut().zip(quads) {
            *w = word([q[0], q[1], q[2], q[3]]);
        }
        for (g, w) in out.iter_mut().enumerate().take(groups).skip(whole) {
            *w = Self::pack(row, g);
        }
    }

    #[inline(always)]
    fn tile<const R: usize, const C: usize>(
        a: &[RowWords; R],
        groups: usize,
        panel: &[u32],
    ) -> [[i32; C]; R] {
        if C != COL_TILE {
            return portable::<R, C>(a, groups, panel);
        }
        lanes::tile::<Acc16, NV, R, C>(a, groups, panel, None)
    }

    // With 256-bit compares.
    cols::vector_cols!();
}

/// The same tile in plain Rust (`i32` sums), for tile shapes the vectors do
/// not cover.
#[inline(always)]
fn portable<const R: usize, const C: usize>(
    a: &[RowWords; R],
    groups: usize,
    panel: &[u32],
) -> [[i32; C]; R] {
    let mut acc = [[0i32; C]; R];
    for (k, bk) in (0..PANEL_GROUPS).zip(panel.chunks_exact(C)).take(groups) {
        for (acc_r, row) in acc.iter_mut().zip(a.iter()) {
            let x = row[k].to_le_bytes();
            for (o, &w) in acc_r.iter_mut().zip(bk) {
                for (&p, &q) in x.iter().zip(&w.to_le_bytes()) {
                    *o += i32::from(p as i8) * i32::from(q as i8);
                }
            }
        }
    }
    acc
}

/// A 256-bit vector of sixteen `i16` partial sums, two per 32-bit lane;
/// zero, splat and load are [`Ymm`]'s.
#[derive(Clone, Copy)]
struct Acc16(Ymm);

impl Lanes for Acc16 {
    const W: usize = Ymm::W;

    #[inline(always)]
    fn zero() -> Self {
        Acc16(Ymm::zero())
    }

    #[inline(always)]
    fn splat(w: u32) -> Self {
        Acc16(Ymm::splat(w))
    }

    #[inline(always)]
    fn load(x: &[u32]) -> Self {
        Acc16(Ymm::load(x))
    }

    /// `self + (x0 y0 + x1 y1, x2 y2 + x3 y3)` per lane, in `i16` halves
    /// (`a` the broadcast row word, `b` the panel vector).
    #[inline(always)]
    fn mac(self, a: Self, b: Self) -> Self {
        let (acc, a, b) = (self.0 .0, a.0 .0, b.0 .0);
        // SAFETY: only reached from `sweep` (AVX2 checked).
        Acc16(Ymm(unsafe {
            let products = _mm256_maddubs_epi16(_mm256_abs_epi8(a), _mm256_sign_epi8(b, a));
            _mm256_add_epi16(acc, products)
        }))
    }

    /// Each lane's two `i16` halves, sign-extended and added.
    #[inline(always)]
    fn store(self, out: &mut [i32]) {
        let Ok(out) = <&mut [i32; LANES]>::try_from(out) else {
            return;
        };
        // SAFETY: `out` is 32 writable bytes and the store has no alignment
        // requirement; only reached from `sweep` (AVX2 checked).
        unsafe {
            let lo = _mm256_srai_epi32::<HALF_BITS>(_mm256_slli_epi32::<HALF_BITS>(self.0 .0));
            let hi = _mm256_srai_epi32::<HALF_BITS>(self.0 .0);
            _mm256_storeu_si256(out.as_mut_ptr().cast(), _mm256_add_epi32(lo, hi));
        }
    }
}
