//! The int8 register tile on x86-64 with AVX-512 VNNI `vpdpbusd`, chosen at
//! run time with `std` (CPUID) and at compile time without it
//! (`-C target-feature=+avx512bw,+avx512vnni`).
//!
//! `vpdpbusd` multiplies four unsigned bytes by four signed bytes and adds
//! the four products to a 32-bit lane: 64 multiply-adds per instruction,
//! twice `pmaddwd`'s 32 (see [`super::i8_pmaddwd_build`]). Rows of `a` are made
//! unsigned by adding [`BIAS`] (`a ^ 0x80`), so each lane computes
//! `dot(a, b) + BIAS * sum(b)`; every panel column carries one extra word,
//! `-BIAS * sum(b)`, that starts its accumulators, so the tile is the exact
//! `i32` dot product with no correction afterwards.
//!
//! The whole tiled sweep is compiled inside one `#[target_feature]` entry
//! point ([`sweep`]); the kernel type [`Vnni`] is private to this module and
//! used nowhere else, which is the soundness argument of every intrinsic
//! call below.
#![allow(unsafe_code)]

use core::arch::x86_64::{
    __m512i, _mm512_dpbusd_epi32, _mm512_loadu_si512, _mm512_set1_epi32, _mm512_storeu_si512,
};

use super::cols;
use super::detect;
use super::lanes::{self, Lanes};
use crate::matching::kernel::{self, Kernel};
use crate::matching::kernel::{RowWords, MAX_COL_TILE};
use crate::matching::kernel_i8::I8;
use crate::matching::tiled;
use crate::matching::workspace::Split;

/// Added to every component of `a` to make it unsigned.
const BIAS: i32 = 128;
/// `i8 -> u8` with [`BIAS`] added (flips the sign bit).
const SIGN_BIT: u8 = 0x80;
/// Components (bytes) per 32-bit word.
const BYTES: usize = 4;
/// 32-bit lanes per 512-bit vector.
const LANES: usize = 16;
/// Vectors per tile row.
const NV: usize = 2;
/// Rows per register tile (`ROW_TILE x NV` accumulator registers).
const ROW_TILE: usize = 4;
/// Columns per register tile.
const COL_TILE: usize = NV * LANES;
const _: () = assert!(COL_TILE <= MAX_COL_TILE);

/// Whether this CPU runs [`sweep`]: AVX2 and AVX-512 F, BW and VNNI (see
/// [`detect::avx512_vnni`]).
fn available() -> bool {
    detect::avx512_vnni()
}

/// Runs the VNNI tiled sweep if this CPU has it and `dim` fits a panel;
/// returns whether it ran (the caller then falls back on its own kernel).
pub(crate) fn try_sweep(a: &[i8], b: &[i8], dim: usize, ws: &mut Split<'_>) -> bool {
    if !available() || !tiled::fits::<Vnni>(dim) {
        return false;
    }
    // SAFETY: `available` has checked that the CPU executes AVX2 and AVX-512
    // F, BW and VNNI instructions, the features `sweep` is compiled for.
    unsafe { sweep(a, b, dim, ws) };
    true
}

/// The tiled sweep compiled for AVX-512 VNNI.
///
/// # Safety
/// The CPU must support AVX2 and AVX-512 F, BW and VNNI.
#[target_feature(enable = "avx2,avx512f,avx512bw,avx512vnni")]
unsafe fn sweep(a: &[i8], b: &[i8], dim: usize, ws: &mut Split<'_>) {
    tiled::sweep::<Vnni, ROW_TILE, COL_TILE>(a, b, dim, ws);
}

/// Four bytes as one little-endian word.
#[inline(always)]
fn word(bytes: [u8; BYTES]) -> u32 {
    u32::from_le_bytes(bytes)
}

/// The int8 kernel with biased rows; scores are exact `i32` dot products,
/// as [`I8`]'s.
struct Vnni;

impl Kernel for Vnni {
    kernel::scores_of!(I8);
    kernel::dots_of!(I8);
    const K_PER_WORD: usize = BYTES;
    /// The accumulator start `-BIAS * sum(b)`.
    const EXTRA_GROUPS: usize = 1;

    /// Components `4 g..4 g + 4` as signed bytes (zero past the end); the
    /// word after the last data word is `-BIAS * sum(col)`.
    #[inline(always)]
    fn pack(col: &[i8], g: usize) -> u32 {
        if g == col.len().div_ceil(BYTES) {
            let sum: i32 = col.iter().map(|&v| i32::from(v)).sum();
            return (-BIAS * sum) as u32;
        }
        let at = |k: usize| col.get(BYTES * g + k).map_or(0, |&v| v as u8);
        word([at(0), at(1), at(2), at(3)])
    }

    /// Components as biased unsigned bytes; padding and the extra word are
    /// zero (they meet zero panel bytes or are not read).
    #[inline(always)]
    fn pack_row(row: &[i8], groups: usize, out: &mut RowWords) {
        let quads = row.chunks_exact(BYTES);
        let tail = quads.remainder();
        let mut filled = 0;
        for (w, q) in out.iter_mut().zip(quads) {
            *w = word([
                q[0] as u8 ^ SIGN_BIT,
                q[1] as u8 ^ SIGN_BIT,
                q[2] as u8 ^ SIGN_BIT,
                q[3] as u8 ^ SIGN_BIT,
            ]);
            filled += 1;
        }
        if !tail.is_empty() {
            let mut bytes = [0u8; BYTES];
            for (b, &v) in bytes.iter_mut().zip(tail) {
                *b = v as u8 ^ SIGN_BIT;
            }
            if let Some(w) = out.get_mut(filled) {
                *w = word(bytes);
            }
            filled += 1;
        }
        for w in out.iter_mut().take(groups).skip(filled) {
            *w = 0;
        }
    }

    #[inline(always)]
    fn tile<const R: usize, const C: usize>(
        a: &[RowWords; R],
        groups: usize,
        panel: &[u32],
    ) -> [[i32; C]; R] {
        let data = groups.saturating_sub(Self::EXTRA_GROUPS);
        let start = panel.get(data * C..(data + 1) * C).unwrap_or(&[]);
        if C != COL_TILE || start.len() != C {
            return portable::<R, C>(a, data, panel, start);
        }
        lanes::tile::<Zmm, NV, R, C>(a, data, panel, Some(start))
    }

    cols::vector_cols!();
}

/// The same tile in plain Rust, for tile shapes the vectors do not cover.
#[inline(always)]
fn portable<const R: usize, const C: usize>(
    a: &[RowWords; R],
    data: usize,
    panel: &[u32],
    start: &[u32],
) -> [[i32; C]; R] {
    let mut acc = [[0i32; C]; R];
    for acc_r in acc.iter_mut() {
        for (o, &s) in acc_r.iter_mut().zip(start) {
            *o = s as i32;
        }
    }
    for (k, bk) in panel.chunks_exact(C).take(data).enumerate() {
        for (acc_r, row) in acc.iter_mut().zip(a.iter()) {
            let x = row[k].to_le_bytes();
            for (o, &w) in acc_r.iter_mut().zip(bk) {
                let y = w.to_le_bytes();
                for (&p, &q) in x.iter().zip(&y) {
                    *o += i32::from(p) * i32::from(q as i8);
                }
            }
        }
    }
    acc
}

/// A 512-bit vector of sixteen `i32` lanes.
#[derive(Clone, Copy)]
struct Zmm(__m512i);

impl Lanes for Zmm {
    const W: usize = LANES;

    #[inline(always)]
    fn zero() -> Self {
        Self::splat(0)
    }

    #[inline(always)]
    fn splat(w: u32) -> Self {
        // SAFETY: only reached from `sweep`, compiled for AVX-512 F, which the
        // caller of `sweep` has checked (the `Vnni` kernel is private to it).
        Zmm(unsafe { _mm512_set1_epi32(w as i32) })
    }

    #[inline(always)]
    fn load(x: &[u32]) -> Self {
        let Ok(x) = <&[u32; LANES]>::try_from(x) else {
            return Self::zero();
        };
        // SAFETY: `x` is 64 readable bytes and the load has no alignment
        // requirement; only reached from `sweep` (AVX-512 F checked).
        Zmm(unsafe { _mm512_loadu_si512(x.as_ptr().cast()) })
    }

    /// `self + sum of the four u8 x i8 products` in each lane (`a` the
    /// unsigned row word, `b` the signed panel vector).
    #[inline(always)]
    fn mac(self, a: Self, b: Self) -> Self {
        // SAFETY: only reached from `sweep`, compiled for AVX-512 VNNI, which
        // its caller has checked.
        Zmm(unsafe { _mm512_dpbusd_epi32(self.0, a.0, b.0) })
    }

    #[inline(always)]
    fn store(self, out: &mut [i32]) {
        let Ok(out) = <&mut [i32; LANES]>::try_from(out) else {
            return;
        };
        // SAFETY: `out` is 64 writable bytes and the store has no alignment
        // requirement; only reached from `sweep` (AVX-512 F checked).
        unsafe { _mm512_storeu_si512(out.as_mut_ptr().cast(), self.0) }
    }
}
