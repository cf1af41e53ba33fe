//! The int8 `pmaddwd` register tile with 256-bit AVX2 vectors, chosen at run
//! time (CPUID, with `std`) when the build itself targets less than AVX2.
//!
//! A default `x86_64` build only assumes SSE2, so [`super::madd_x86`]
//! compiles its 128-bit tile; most x86 CPUs without AVX-512 VNNI (laptops,
//! AMD Zen 2/3 servers) have AVX2, which doubles the lanes per
//! multiply-add. Builds with `-C target-feature=+avx2` (or a `target-cpu`
//! that has it) do not compile this module: the tile there is AVX2 already.
//!
//! As in [`super::vnni_x86`], the whole tiled sweep is compiled inside one
//! `#[target_feature]` entry point ([`sweep`]), and the kernel type [`Avx2`]
//! is private to this module, which is the soundness argument of every
//! intrinsic call below. Scores are the same exact `i32` dot products as
//! [`I8`]'s: only the tile differs.
#![allow(unsafe_code)]

use super::cols_x86;
use super::kernel_i8::I8;
use super::lanes_x86::{self, Ymm};
use super::sweep::{self, Kernel};
use super::tiled::{self, RowWords, MAX_COL_TILE};
use super::workspace::Split;

/// 32-bit lanes per 256-bit vector.
const LANES: usize = 8;
/// Vectors per tile row.
const NV: usize = 2;
/// Rows per register tile (`ROW_TILE x NV` accumulators of 16 registers).
const ROW_TILE: usize = 4;
/// Columns per register tile.
const COL_TILE: usize = NV * LANES;
const _: () = assert!(COL_TILE <= MAX_COL_TILE);

/// Whether this CPU runs [`sweep`]: AVX2, detected once by `std` (cached by
/// its CPUID probe). Without `std` there is no probe and the build's own
/// (pre-AVX2) tile is used.
fn available() -> bool {
    #[cfg(feature = "std")]
    {
        std::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(feature = "std"))]
    {
        false
    }
}

/// Runs the AVX2 tiled sweep if this CPU has AVX2 and `dim` fits a panel;
/// returns whether it ran (the caller then falls back on its own tile).
pub(super) fn try_sweep(a: &[i8], b: &[i8], dim: usize, ws: &mut Split<'_>) -> bool {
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
    sweep::scores_of!(I8);
    sweep::packing_of!(I8);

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
        lanes_x86::tile::<Ymm, NV, R, C>(a, groups, panel, None)
    }

    // With 256-bit compares.
    cols_x86::vector_cols!();

    /// Only through the checked entry point; never compiled without it.
    fn sweep_tiled(a: &[i8], b: &[i8], dim: usize, ws: &mut Split<'_>) {
        if !try_sweep(a, b, dim, ws) {
            I8::sweep_tiled(a, b, dim, ws);
        }
    }
}
