//! The int8 register tile on x86-64 with AVX2 `vpmaddubsw` and 16-bit
//! accumulators, for descriptors whose norms bound every partial sum.
//!
//! `vpmaddubsw` multiplies unsigned by signed bytes and adds adjacent pairs
//! into `i16` lanes: 32 multiply-adds per instruction, twice `vpmaddwd`'s 16
//! (see [`super::i8_avx2_pmaddwd`]), and the bytes need no widening. The
//! panel bytes `y` (columns of `b`) enter as they are; a row byte `x` of `a`
//! enters in one of two forms, chosen per register tile (see
//! [`super::i8_avx2_mac`] for the two loops):
//!
//! - biased, when every component of the tile's rows is in `-64..64`: `x +
//!   64` as an unsigned byte, at most 127, so no pair sum can saturate (`2 *
//!   127 * 128 < 2^15`). Each lane then sums `(x + 64) y` instead of `x y`;
//!   its accumulators start at `-64` times the sum of its column's
//!   components (one extra panel word per column, packed once), so the
//!   wrapping `i16` sums end at exactly `x . y` over that lane's components.
//!   Per 32 multiply-adds one `vpmaddubsw` and one `vpaddw`;
//! - signed, for any other tile: `|x|` as the unsigned byte and the panel
//!   byte as `sign(x) * y` (`vpsignb`), so each product is exactly `x * y`;
//!   one `vpsignb` more per 32 multiply-adds.
//!
//! The `i16` lanes end exact only if the final sum of each lane is in the
//! `i16` range (the sums wrap, so partial sums may leave it). Every lane sums
//! the products of a subset of components, and by Cauchy-Schwarz `|sum over
//! S of x y| <= |x| |y|`, so it suffices that `max |a_i| * max |b_j| <=
//! i16::MAX` (checked by [`within_i16`]) and that `b` holds no `-128` (whose
//! sign flip does not fit a byte). Quantized unit descriptors
//! (`crate::quant`, norm at most about 131) always pass; other inputs go to
//! the `i32` tiles. The scores are then the same exact dot products as
//! [`I8`]'s, widened to `i32` (one `vpmaddwd` with ones adds each lane's two
//! `i16` halves) and offered to the bests while still in registers
//! ([`super::fused_ymm`]).
//!
//! The whole tiled sweep is compiled inside one `#[target_feature]` entry
//! point ([`sweep`]); the kernel type [`Bytes`] is private to this module,
//! which is the soundness argument of every intrinsic call below.
#![allow(unsafe_code)]

use core::arch::x86_64::__m256i;

use super::cols;
use super::detect;
use super::fused_ymm;
use super::i8_avx2_mac::{self, BIAS};
use super::lanes::{Lanes, Ymm};
use crate::matching::kernel::{self, Kernel};
use crate::matching::kernel::{PanelCols, RowBest, RowWords, MAX_COL_TILE, PANEL_GROUPS};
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
/// Where a packed row's biased words start (after at most this many
/// signed words: `dim <= 128`).
const BIASED_WORDS: usize = PANEL_GROUPS / 2;
/// The packed row word that is 1 where the row has biased words (every
/// component in `-BIAS..BIAS`), else 0: the last one, which a row of at most
/// [`MAX_BIASED_GROUPS`] words leaves free.
const FLAG_WORD: usize = PANEL_GROUPS - 1;
/// The sign bit of a byte.
const SIGN_BIT: u8 = 0x80;
/// Most data words of a row with biased words (`dim <= 124`).
const MAX_BIASED_GROUPS: usize = FLAG_WORD - BIASED_WORDS;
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
    if !available() || dim.div_ceil(BYTES) > BIASED_WORDS || !within_i16(a, b, dim) {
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
    const EXTRA_GROUPS: usize = 1;

    /// Components `4 g..4 g + 4` (zero past the end); the extra word is the
    /// biased tile's accumulator start, [`start_word`].
    #[inline(always)]
    fn pack(col: &[i8], g: usize) -> u32 {
        if g == col.len().div_ceil(BYTES) {
            return start_word(col);
        }
        let at = |k: usize| col.get(BYTES * g + k).copied().unwrap_or(0);
        word([at(0), at(1), at(2), at(3)])
    }

    /// The signed words (whole quads branch-free, the tail and padding as
    /// in [`Self::pack`]) and, where the row allows, the biased words
    /// (`x + BIAS` as unsigned bytes) from `BIASED_WORDS` on, with the
    /// row's [`FLAG_WORD`].
    #[inline(always)]
    fn pack_row(row: &[i8], groups: usize, out: &mut RowWords) {
        let data = groups.saturating_sub(Self::EXTRA_GROUPS).min(BIASED_WORDS);
        let quads = row.chunks_exact(BYTES);
        let whole = quads.len();
        for (w, q) in out.iter_mut().zip(quads) {
            *w = word([q[0], q[1], q[2], q[3]]);
        }
        for (g, w) in out.iter_mut().enumerate().take(data).skip(whole) {
            *w = Self::pack(row, g);
        }
        // Branch-free, so it vectorises: a component is in `-BIAS..BIAS`
        // exactly when adding `BIAS` leaves the sign bit clear.
        let outside = row
            .iter()
            .fold(0u8, |acc, &v| acc | (v.wrapping_add(BIAS) as u8));
        let biased = data <= MAX_BIASED_GROUPS && outside & SIGN_BIT == 0;
        out[FLAG_WORD] = u32::from(biased);
        if biased {
            let (signed, rest) = out.split_at_mut(BIASED_WORDS);
            for (u, &w) in rest.iter_mut().zip(signed.iter()).take(data) {
                *u =
                    u32::from_le_bytes(w.to_le_bytes().map(|v| (v as i8).wrapping_add(BIAS) as u8));
            }
        }
    }

    #[inline(always)]
    fn tile<const R: usize, const C: usize>(
        a: &[RowWords; R],
        groups: usize,
        panel: &[u32],
    ) -> [[i32; C]; R] {
        let data = groups.saturating_sub(Self::EXTRA_GROUPS);
        if C != COL_TILE || data > BIASED_WORDS {
            return portable::<R, C>(a, data, panel);
        }
        store::<R, C>(&scores::<R>(a, data, panel))
    }

    /// The scores stay in registers, for [`fused_ymm::offer`] (full panels).
    #[inline(always)]
    fn sweep_panel<const R: usize, const C: usize>(
        a: &[RowWords; R],
        groups: usize,
        panel: &[u32],
        rows: &mut [RowBest<i32>; R],
        cols: PanelCols<'_>,
        i0: usize,
    ) {
        let data = groups.saturating_sub(Self::EXTRA_GROUPS);
        if C != COL_TILE || data > BIASED_WORDS {
            let s = portable::<R, C>(a, data, panel);
            kernel::offer_tile::<Self, R, C>(&s, rows, cols, i0);
            return;
        }
        let s = scores::<R>(a, data, panel);
        let mut cols = cols;
        // SAFETY: only reached from `sweep` (AVX2 checked), into which it is
        // inlined.
        if unsafe { fused_ymm::offer(&s, rows, &mut cols, i0) } {
            return;
        }
        kernel::offer_tile::<Self, R, C>(&store::<R, C>(&s), rows, cols, i0);
    }

    // With 256-bit compares.
    cols::vector_cols!();
}

/// The biased tile's accumulator start for column `col`: in the low
/// (high) `i16` half, `-BIAS` times the sum of the components that meet that
/// half (the first (last) two bytes of every word), wrapping.
fn start_word(col: &[i8]) -> u32 {
    let mut half = [0i32; 2];
    for (pair, p) in col.chunks(BYTES / 2).zip([0, 1].into_iter().cycle()) {
        half[p] += pair.iter().map(|&v| i32::from(v)).sum::<i32>();
    }
    let start = half.map(|h| (-i32::from(BIAS) * h) as u16);
    u32::from(start[0]) | (u32::from(start[1]) << u16::BITS)
}

/// Scores of `R` packed rows against a panel of `COL_TILE` columns over
/// `data <= BIASED_WORDS` word groups, as `i32` lanes (row `r`, columns
/// `8 v..8 v + 8` in `[r][v]`): biased where all `R` rows have biased words.
#[inline(always)]
fn scores<const R: usize>(a: &[RowWords; R], data: usize, panel: &[u32]) -> [[__m256i; NV]; R] {
    let start = panel.get(data * COL_TILE..(data + 1) * COL_TILE);
    let biased = match start {
        Some(start) if a.iter().all(|row| row[FLAG_WORD] != 0) => {
            i8_avx2_mac::biased::<R, NV>(a, BIASED_WORDS, data, panel, start)
        }
        _ => None,
    };
    biased.unwrap_or_else(|| i8_avx2_mac::signed::<R, NV>(a, data, panel))
}

/// The scores of [`scores`] as a `C == COL_TILE` column tile in memory.
#[inline(always)]
fn store<const R: usize, const C: usize>(s: &[[__m256i; NV]; R]) -> [[i32; C]; R] {
    let mut out = [[0i32; C]; R];
    for (out_r, s_r) in out.iter_mut().zip(s.iter()) {
        for (o, &v) in out_r.chunks_exact_mut(LANES).zip(s_r.iter()) {
            Ymm(v).store(o);
        }
    }
    out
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
