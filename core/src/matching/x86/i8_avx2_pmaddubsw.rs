//! The int8 register tile on x86-64 with AVX2 `vpmaddubsw` and 16-bit
//! accumulators, for descriptors whose norms bound every partial sum.
//!
//! `vpmaddubsw` multiplies unsigned by signed bytes and adds adjacent pairs
//! into `i16` lanes: 32 multiply-adds per instruction, twice `vpmaddwd`'s 16
//! (see [`super::i8_avx2_pmaddwd`]), and the bytes need no widening. A signed row
//! byte `x` enters as `|x|` (packed once per row and block beside the signed
//! bytes, so the tile needs no `vpabsb`), the panel byte `y` as
//! `sign(x) * y` (`vpsignb`), so each product is exactly `x * y`: per 32
//! multiply-adds one `vpsignb`, one `vpmaddubsw` and one `vpaddw`.
//!
//! The `i16` lanes are exact only if no partial sum leaves the `i16` range.
//! Every lane sums the products of a subset of components, and by
//! Cauchy-Schwarz `|sum over S of x y| <= |x| |y|`, so it suffices that
//! `max |a_i| * max |b_j| <= i16::MAX` (checked by [`within_i16`]) and that
//! `b` holds no `-128` (whose sign flip does not fit a byte). Quantized unit
//! descriptors (`crate::quant`, norm at most about 131) always pass; other
//! inputs go to the `i32` tiles. The scores are then the same exact dot
//! products as [`I8`]'s, widened to `i32` when the tile is stored (one
//! `vpmaddwd` with ones adds each lane's two `i16` halves).
//!
//! The whole tiled sweep is compiled inside one `#[target_feature]` entry
//! point ([`sweep`]); the kernel type [`Bytes`] is private to this module,
//! which is the soundness argument of every intrinsic call below.
#![allow(unsafe_code)]

use core::arch::x86_64::{
    _mm256_add_epi16, _mm256_madd_epi16, _mm256_maddubs_epi16, _mm256_set1_epi16, _mm256_sign_epi8,
};

use super::cols;
use super::detect;
use super::lanes::{Lanes, Ymm};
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
/// Where a packed row's magnitude words start (after at most this many
/// signed words: `dim <= 128`).
const ABS_WORDS: usize = PANEL_GROUPS / 2;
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
    if !available() || dim.div_ceil(BYTES) > ABS_WORDS || !within_i16(a, b, dim) {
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

    /// Whole quads branch-free; the tail and the padding as in
    /// [`Self::pack`]. Words `ABS_WORDS..ABS_WORDS + groups` get the same
    /// components' magnitudes (`|x|` as unsigned bytes), so the tile needs no
    /// `vpabsb`.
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
        let (signed, magnitudes) = out.split_at_mut(ABS_WORDS);
        for (m, &w) in magnitudes.iter_mut().zip(signed.iter()).take(groups) {
            *m = u32::from_le_bytes(w.to_le_bytes().map(|v| (v as i8).unsigned_abs()));
        }
    }

    #[inline(always)]
    fn tile<const R: usize, const C: usize>(
        a: &[RowWords; R],
        groups: usize,
        panel: &[u32],
    ) -> [[i32; C]; R] {
        if C != COL_TILE || groups > ABS_WORDS {
            return portable::<R, C>(a, groups, panel);
        }
        tile16::<R, C>(a, groups, panel)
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

/// Scores of `R` packed rows against a panel of `C == NV * 8` columns over
/// `groups <= ABS_WORDS` word groups: per row and word group, the row word
/// and its magnitudes are broadcast once; per panel vector, `vpsignb` gives
/// the panel bytes the row's signs, `vpmaddubsw` multiplies them by the
/// magnitudes and adds adjacent pairs, `vpaddw` accumulates in `i16`. Each
/// lane's two `i16` halves are summed into `i32` by one `vpmaddwd` with ones
/// at the end.
#[inline(always)]
fn tile16<const R: usize, const C: usize>(
    a: &[RowWords; R],
    groups: usize,
    panel: &[u32],
) -> [[i32; C]; R] {
    let mut acc = [[Ymm::zero(); NV]; R];
    for (k, bk) in panel.chunks_exact(C).take(groups).enumerate() {
        let mut bv = [Ymm::zero(); NV];
        for (v, w) in bv.iter_mut().zip(bk.chunks_exact(LANES)) {
            *v = Ymm::load(w);
        }
        for (acc_r, row) in acc.iter_mut().zip(a.iter()) {
            let signs = Ymm::splat(row[k]).0;
            let magnitudes = Ymm::splat(row[ABS_WORDS + k]).0;
            for (o, y) in acc_r.iter_mut().zip(bv.iter()) {
                // SAFETY: only reached from `sweep` (AVX2 checked).
                o.0 = unsafe {
                    let signed = _mm256_sign_epi8(y.0, signs);
                    _mm256_add_epi16(o.0, _mm256_maddubs_epi16(magnitudes, signed))
                };
            }
        }
    }
    let mut out = [[0i32; C]; R];
    // SAFETY: only reached from `sweep` (AVX2 checked).
    let ones = unsafe { _mm256_set1_epi16(1) };
    for (out_r, acc_r) in out.iter_mut().zip(acc.iter()) {
        for (o, v) in out_r.chunks_exact_mut(LANES).zip(acc_r.iter()) {
            // SAFETY: only reached from `sweep` (AVX2 checked).
            Ymm(unsafe { _mm256_madd_epi16(v.0, ones) }).store(o);
        }
    }
    out
}
