//! The int8 `vpmaddwd` register tile with 256-bit AVX2 vectors, chosen at
//! run time (CPUID, with `std`) for inputs the 16-bit tile of
//! [`super::i8_avx2_pmaddubsw`] does not admit.
//!
//! A default `x86_64` build only assumes SSE2, so [`super::i8_pmaddwd_build`]
//! compiles a 128-bit tile; most x86 CPUs without AVX-512 VNNI (laptops,
//! AMD Zen 2/3 servers) have AVX2, which doubles the lanes per
//! multiply-add.
//!
//! As in [`super::i8_avx512_vnni`], the whole tiled sweep is compiled inside one
//! `#[target_feature]` entry point ([`sweep`]), and the kernel type [`Avx2`]
//! is private to this module, which is the soundness argument of every
//! intrinsic call below. Scores are the same exact `i32` dot products as
//! [`I8`]'s: only the tile differs.
#![allow(unsafe_code)]

use super::cols;
use super::detect;
use super::lanes::{self, Ymm};
use crate::matching::kernel::{self, Kernel};
use crate::matching::kernel::{RowWords, MAX_COL_TILE};
use crate::matching::kernel_i8::I8;
use crate::matching::tiled;
use crate::matching::workspace::Split;

/// 32-bit lanes per 256-bit vector.
const LANES: usize = 8;
/// Vectors per tile row.
const NV: usize = 2;
/// Rows per register tile (`ROW_TILE x NV` accumulators of 16 registers).
const ROW_TILE: usize = 4;
/// Columns per register tile.
const COL_TILE: usize = NV * LANES;
const _: () = assert!(COL_TILE <= MAX_COL_TILE);

/// Whether this CPU runs [`sweep`]: AVX2 (see [`detect::avx2`]).
fn available() -> bool {
    detect::avx2()
}

/// Runs the AVX2 tiled sweep if this CPU has AVX2 and `dim` fits a panel;
/// returns whether it ran (the caller then falls back on its own tile).
pub(crate) fn try_sweep(a: &[i8], b: &[i8], dim: usize, ws: &mut Split<'_>) -> bool {
    if !available() || !tiled::fits::<Avx2>(dim) {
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
    tiled::sweep::<Avx2, ROW_TILE, COL_TILE>(a, b, dim, ws);
}

/// [`I8`] with a 256-bit tile.
struct Avx2;

impl Kernel for Avx2 {
    kernel::scores_of!(I8);
    kernel::dots_of!(I8);
    kernel::packing_of!(I8);

    /// One `vpmaddwd` + `vpaddd` per row, panel vector and word group; any
    /// other tile shape goes to [`I8`]'s portable tile.
    #[inline(always)]
    fn tile<const R: usize, const C: usize>(
        a: &[RowWords; R],
        groups: usize,
        panel: &[u32],
    ) -> [[i32; C]; R] {
        if C != COL_TILE {
            return I8::tile::<R, C>(a, groups, panel);
        }
        lanes::tile::<Ymm, NV, R, C>(a, groups, panel, None)
    }

    // With 256-bit compares.
    cols::vector_cols!();
}
