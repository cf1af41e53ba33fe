//! The portable int8 kernel: dot products with exact `i32` accumulation,
//! written so that LLVM turns them into widening multiply-adds (`pmaddwd` on
//! x86, `smull`/`saddw` on NEON), and the portable register tile.
//!
//! Every architecture kernel computes the same scores; this one is the
//! reference they fall back on.

use super::kernel::{Kernel, RowWords, PANEL_GROUPS};
use crate::quant::QUANT_SCALE;

/// Largest product of two int8 values in magnitude (`-128 * -128`).
const MAX_PRODUCT: usize = 128 * 128;
/// Largest descriptor dimension whose dot products cannot overflow `i32`.
pub const MAX_I8_DIM: usize = i32::MAX as usize / MAX_PRODUCT;
/// Rows per register tile of the portable tiled sweep (x86-64 uses the
/// `pmaddwd` tiles instead).
#[cfg(not(target_arch = "x86_64"))]
pub(crate) const ROW_TILE: usize = 4;
/// Columns per register tile of the portable tiled sweep (4 x 4 lanes on NEON).
#[cfg(not(target_arch = "x86_64"))]
pub(crate) const COL_TILE: usize = 16;
#[cfg(not(target_arch = "x86_64"))]
const _: () = assert!(COL_TILE <= super::kernel::MAX_COL_TILE);

/// Two components as the low and high `i16` halves of a word.
#[inline(always)]
fn word(lo: i8, hi: i8) -> u32 {
    u32::from(i16::from(lo) as u16) | (u32::from(i16::from(hi) as u16) << HALF_BITS)
}

/// The two `i16` halves of a packed word, widened.
#[inline(always)]
fn halves(w: u32) -> (i32, i32) {
    (i32::from(w as i16), i32::from((w >> HALF_BITS) as i16))
}

/// Bits of the low `i16` half of a packed panel word.
const HALF_BITS: u32 = 16;
/// Independent partial sums per dot product.
const LANES: usize = 16;

/// The int8 kernel.
pub(crate) struct I8;

impl Kernel for I8 {
    type Elem = i8;
    type Score = i32;
    const WORST: i32 = i32::MIN;
    const UNIT: f32 = QUANT_SCALE * QUANT_SCALE;
    const BLOCK_BYTES: usize = 128 * 1024;

    #[inline(always)]
    fn to_word(s: i32) -> u32 {
        s as u32
    }

    #[inline(always)]
    fn from_word(w: u32) -> i32 {
        w as i32
    }

    #[inline(always)]
    fn score_f32(s: i32) -> f32 {
        s as f32
    }

    #[inline(always)]
    fn dot_fixed<const D: usize>(a: &[i8; D], b: &[i8; D]) -> i32 {
        dot_fixed(a, b)
    }

    const K_PER_WORD: usize = 2;

    /// Two components as the low and high `i16` halves of the word.
    fn pack(col: &[i8], g: usize) -> u32 {
        let at = |k: usize| col.get(k).copied().unwrap_or(0);
        word(at(2 * g), at(2 * g + 1))
    }

    /// Branch-free over whole pairs, so it vectorises.
    #[inline(always)]
    fn pack_row(row: &[i8], groups: usize, out: &mut RowWords) {
        let pairs = row.chunks_exact(2);
        let odd = pairs.remainder().first().copied();
        let mut filled = 0;
        for (w, p) in out.iter_mut().zip(pairs) {
            *w = word(p[0], p[1]);
            filled += 1;
        }
        if let (Some(x), Some(w)) = (odd, out.get_mut(filled)) {
            *w = word(x, 0);
        }
        for w in out
            .iter_mut()
            .take(groups)
            .skip(filled + usize::from(odd.is_some()))
        {
            *w = 0;
        }
    }

    /// Per row and pair of components, one `i16 x i16` pair multiply-add
    /// of `C` lanes.
    #[inline(always)]
    fn tile<const R: usize, const C: usize>(
        a: &[RowWords; R],
        groups: usize,
        panel: &[u32],
    ) -> [[i32; C]; R] {
        let mut acc = [[0i32; C]; R];
        for (k, bk) in (0..PANEL_GROUPS).zip(panel.chunks_exact(C)).take(groups) {
            let Ok(bk) = <&[u32; C]>::try_from(bk) else {
                continue;
            };
            for (acc_r, row) in acc.iter_mut().zip(a.iter()) {
                let (x0, x1) = halves(row[k]);
                for (o, &w) in acc_r.iter_mut().zip(bk) {
                    let (y0, y1) = halves(w);
                    *o += x0 * y0 + x1 * y1;
                }
            }
        }
        acc
    }

    #[inline(always)]
    fn dot(a: &[i8], b: &[i8]) -> i32 {
        let mut acc = [0i32; LANES];
        for (k, (&x, &y)) in a.iter().zip(b).enumerate() {
            acc[k % LANES] += i32::from(x) * i32::from(y);
        }
        acc.iter().sum()
    }
}

/// Fixed-length dot product: `LANES` partial sums, which LLVM turns into
/// widening multiply-adds (`pmaddwd` on x86, `smull`/`saddw` on NEON);
/// measured faster on x86 than the single-accumulator form (the aarch64
/// `+dotprod` kernel uses that one, for `sdot`).
#[inline(always)]
fn dot_fixed<const D: usize>(a: &[i8; D], b: &[i8; D]) -> i32 {
    let mut acc = [0i32; LANES];
    for k in 0..D / LANES {
        for l in 0..LANES {
            acc[l] += i32::from(a[k * LANES + l]) * i32::from(b[k * LANES + l]);
        }
    }
    let mut tail = 0;
    for k in D / LANES * LANES..D {
        tail += i32::from(a[k]) * i32::from(b[k]);
    }
    tail + acc.iter().sum::<i32>()
}
