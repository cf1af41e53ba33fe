//! The f32 register tile with 256-bit AVX vectors and AVX column bests,
//! chosen at run time (CPUID, with `std`).
//!
//! A default `x86_64` build only assumes SSE2, so [`F32`]'s portable tile
//! is vectorised 4 lanes wide. Here the same tiled sweep is compiled inside a
//! `#[target_feature(enable = "avx")]` entry point ([`sweep`]): the tile is
//! always inlined, so LLVM vectorises it 8 lanes wide. Rust does not contract
//! `a * b + c` into an FMA, and each column's sum runs over `k` in the same
//! order at every width, so the scores are bit for bit those of the SSE2
//! tile. Builds with `-C target-feature=+avx` compile [`F32`]'s tile for AVX
//! already; this kernel then adds the vector column bests.
#![allow(unsafe_code)]

use super::cols;
use super::detect;
use crate::matching::kernel::{self, Kernel};
use crate::matching::kernel::{RowWords, MAX_COL_TILE};
use crate::matching::kernel_f32::F32;
use crate::matching::tiled;
use crate::matching::workspace::Split;

/// Rows per register tile.
const ROW_TILE: usize = 4;
/// Columns per register tile: two 8-lane vectors.
const COL_TILE: usize = 16;
const _: () = assert!(COL_TILE <= MAX_COL_TILE);

/// Whether this CPU runs [`sweep`]: AVX (see [`detect::avx`]).
fn available() -> bool {
    detect::avx()
}

/// Runs the AVX tiled sweep if this CPU has AVX; returns whether it ran (the
/// caller then uses its own tile). The caller has checked that `dim` fits.
pub(crate) fn try_sweep(a: &[f32], b: &[f32], dim: usize, ws: &mut Split<'_>) -> bool {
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

/// [`F32`] with the AVX column-best update ([`super::cols`]); private
/// to this module, so only reached from [`sweep`].
struct Avx;

impl Kernel for Avx {
    kernel::scores_of!(F32);
    kernel::dots_of!(F32);
    kernel::packing_of!(F32);

    #[inline(always)]
    fn tile<const R: usize, const C: usize>(
        a: &[RowWords; R],
        groups: usize,
        panel: &[u32],
    ) -> [[f32; C]; R] {
        F32::tile::<R, C>(a, groups, panel)
    }

    cols::vector_cols!();
}
