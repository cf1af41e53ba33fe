//! The portable f32 kernel: dot products and a register tile written so
//! that LLVM vectorises them.

use super::kernel::{Kernel, RowWords, MAX_COL_TILE, PANEL_GROUPS};

/// Rows per register tile of the tiled sweep.
pub(crate) const ROW_TILE: usize = 4;
/// Columns per register tile: two vectors of 8 lanes with AVX (also with
/// AVX-512: `4 x 32` measured 4x slower there, spilled), 4 x 4 lanes on NEON
/// (32 registers), 2 x 4 on x86 without AVX (16 registers).
pub(crate) const COL_TILE: usize = if cfg!(target_arch = "x86_64") && !cfg!(target_feature = "avx")
{
    8
} else {
    16
};
const _: () = assert!(COL_TILE <= MAX_COL_TILE);

/// Independent partial sums per dot product (a multiple of the SIMD width).
const LANES: usize = 8;

/// The f32 kernel.
pub(crate) struct F32;

/// Pairwise sum of the lanes.
#[inline(always)]
fn reduce(mut acc: [f32; LANES]) -> f32 {
    let mut width = LANES / 2;
    while width > 0 {
        for l in 0..width {
            acc[l] += acc[l + width];
        }
        width /= 2;
    }
    acc[0]
}

impl Kernel for F32 {
    type Elem = f32;
    type Score = f32;
    const WORST: f32 = f32::NEG_INFINITY;
    const UNIT: f32 = 1.0;
    const BLOCK_BYTES: usize = 256 * 1024;

    #[inline(always)]
    fn to_word(s: f32) -> u32 {
        s.to_bits()
    }

    #[inline(always)]
    fn from_word(w: u32) -> f32 {
        f32::from_bits(w)
    }

    #[inline(always)]
    fn score_f32(s: f32) -> f32 {
        s
    }

    #[inline(always)]
    fn dot_fixed<const D: usize>(a: &[f32; D], b: &[f32; D]) -> f32 {
        let mut acc = [0.0f32; LANES];
        for k in 0..D / LANES {
            for l in 0..LANES {
                acc[l] += a[k * LANES + l] * b[k * LANES + l];
            }
        }
        let mut tail = 0.0;
        for k in D / LANES * LANES..D {
            tail += a[k] * b[k];
        }
        tail + reduce(acc)
    }

    const K_PER_WORD: usize = 1;

    fn pack(col: &[f32], g: usize) -> u32 {
        col.get(g).map_or(0, |v| v.to_bits())
    }

    /// One broadcast multiply-add of `C` lanes per row per component.
    #[inline(always)]
    fn tile<const R: usize, const C: usize>(
        a: &[RowWords; R],
        groups: usize,
        panel: &[u32],
    ) -> [[f32; C]; R] {
        let mut acc = [[0.0f32; C]; R];
        for (k, bk) in (0..PANEL_GROUPS).zip(panel.chunks_exact(C)).take(groups) {
            let Ok(bk) = <&[u32; C]>::try_from(bk) else {
                continue;
            };
            for (acc_r, row) in acc.iter_mut().zip(a.iter()) {
                let x = f32::from_bits(row[k]);
                for (o, &w) in acc_r.iter_mut().zip(bk) {
                    *o += x * f32::from_bits(w);
                }
            }
        }
        acc
    }

    #[inline(always)]
    fn dot(a: &[f32], b: &[f32]) -> f32 {
        let mut acc = [0.0f32; LANES];
        for (k, (x, y)) in a.iter().zip(b).enumerate() {
            acc[k % LANES] += x * y;
        }
        reduce(acc)
    }
}
