//! The f32 register tile with 256-bit AVX vectors, chosen at run time
//! (CPUID, with `std`) when the build itself targets less than AVX.
//!
//! A default `x86_64` build only assumes SSE2, so [`F32`]'s portable tile
//! is vectorised 4 lanes wide. Here the same tiled sweep is compiled inside a
//! `#[target_feature(enable = "avx")]` entry point ([`sweep`]): the tile is
//! always inlined, so LLVM vectorises it 8 lanes wide. Rust does not contract
//! `a * b + c` into an FMA, and each column's sum runs over `k` in the same
//! order at every width, so the scores are bit for bit those of the SSE2
//! tile. Builds with `-C target-feature=+avx` (or a `target-cpu` that has it)
//! do not compile this module.
#![allow(unsafe_code)]

use super::cols_x86;
use super::kernel_f32::F32;
use super::sweep::{self, Kernel};
use super::tiled::{self, RowWords, MAX_COL_TILE};
use super::workspace::Split;

/// Rows per register tile.
const ROW_TILE: usize = 4;
/// Columns per register tile: two 8-lane vectors.
const COL_TILE: usize = 16;
const _: () = assert!(COL_TILE <= MAX_COL_TILE);

/// Whether this CPU runs [`sweep`]: AVX (with the OS saving its registers),
/// detected once by `std`. Without `std` there is no probe.
fn available() -> bool {
    #[cfg(feature = "std")]
    {
        std::is_x86_feature_detected!("avx")
    }
    #[cfg(not(feature = "std"))]
    {
        false
    }
}

/// Runs the AVX tiled sweep if this CPU has AVX; returns whether it ran (the
/// caller then uses its own tile). The caller has checked that `dim` fits.
pub(super) fn try_sweep(a: &[f32], b: &[f32], dim: usize, ws: &mut Split<'_>) -> bool {
    if !available() {
        return false;
    }
    // SAFETY: `available` has checked that the CPU executes AVX
    // instructions, the feature `sweep` is compiled for.
    unsafe { sweep(a, b, dim, ws) };
    true
}

/// The tiled f32 sweep compiled for AVX.
///
/// # Safety
/// The CPU must support AVX.
#[target_feature(enable = "avx")]
unsafe fn sweep(a: &[f32], b: &[f32], dim: usize, ws: &mut Split<'_>) {
    tiled::sweep::<Avx, ROW_TILE, COL_TILE>(a, b, dim, ws);
}

/// [`F32`] with the AVX column-best update ([`super::cols_x86`]); private
/// to this module, so only reached from [`sweep`].
struct Avx;

impl Kernel for Avx {
    sweep::scores_of!(F32);
    sweep::packing_of!(F32);

    #[inline(always)]
    fn tile<const R: usize, const C: usize>(
        a: &[RowWords; R],
        groups: usize,
        panel: &[u32],
    ) -> [[f32; C]; R] {
        F32::tile::<R, C>(a, groups, panel)
    }

    cols_x86::vector_cols!();

    /// Only through the checked entry point.
    fn sweep_tiled(a: &[f32], b: &[f32], dim: usize, ws: &mut Split<'_>) {
        if !try_sweep(a, b, dim, ws) {
            F32::sweep_tiled(a, b, dim, ws);
        }
    }
}
