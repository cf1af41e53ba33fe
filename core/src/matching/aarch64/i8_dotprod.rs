//! The int8 dot product of the column-blocked sweep (int8 `dim > 128`) with
//! the aarch64 dot-product extension: one accumulator, which LLVM turns into
//! `sdot` (4 instructions for 64 pairs). Compiled only when the build
//! enables it (`-C target-feature=+dotprod`, or a `target-cpu` that has
//! it). The scores are the same exact `i32` dot products as [`I8`]'s.

use crate::matching::kernel::{self, Kernel, RowWords};
use crate::matching::kernel_i8::I8;
use crate::matching::sweep;
use crate::matching::workspace::Split;

/// The column-blocked int8 sweep with the `sdot` dot product; the caller
/// has reset `ws`.
pub(crate) fn sweep(a: &[i8], b: &[i8], dim: usize, ws: &mut Split<'_>) {
    sweep::blocked::<DotProd>(a, b, dim, ws);
}

/// [`I8`] with a single-accumulator dot product.
struct DotProd;

impl Kernel for DotProd {
    kernel::scores_of!(I8);
    kernel::packing_of!(I8);

    /// One accumulator: LLVM's `sdot` pattern.
    #[inline(always)]
    fn dot_fixed<const D: usize>(a: &[i8; D], b: &[i8; D]) -> i32 {
        a.iter()
            .zip(b)
            .map(|(&x, &y)| i32::from(x) * i32::from(y))
            .sum()
    }

    #[inline(always)]
    fn dot(a: &[i8], b: &[i8]) -> i32 {
        I8::dot(a, b)
    }

    #[inline(always)]
    fn tile<const R: usize, const C: usize>(
        a: &[RowWords; R],
        groups: usize,
        panel: &[u32],
    ) -> [[i32; C]; R] {
        I8::tile::<R, C>(a, groups, panel)
    }
}
