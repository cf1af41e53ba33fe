//! The int8 register tile on x86-64 with `pmaddwd` for the instruction set
//! the build itself enables (SSE2, AVX2 or AVX-512BW): the x86-64 kernel of
//! [`crate::matching::Isa::Scalar`], with no run-time probe.
//!
//! Every panel word holds two components of one column as `i16` halves, and
//! every packed row word two components of one row, so one `pmaddwd` of a
//! panel vector with a broadcast row word gives `x0 * b0 + x1 * b1` in each
//! 32-bit lane. LLVM does not find this from portable code (measured: it
//! emits scalar `imul` or `pmulld`). The intrinsics are `unsafe` to call
//! here; each wrapper states why it is sound.
#![allow(unsafe_code)]

use super::lanes::{self, Lanes};
use crate::matching::kernel::{self, Kernel, RowWords, MAX_COL_TILE};
use crate::matching::kernel_i8::I8;
use crate::matching::tiled;
use crate::matching::workspace::Split;

/// The `isa` module for one instruction set: its vector type, tile shape
/// and [`Lanes`] impl. Only instantiated under a `cfg` that makes the build
/// enable that instruction set, which is why every intrinsic in it is sound.
macro_rules! isa {
    (
        $vec:ident, lanes: $w:literal, vectors: $nv:literal, rows: $rows:literal,
        $zero:ident, $splat:ident, $load:ident, $madd:ident, $add:ident, $store:ident
    ) => {
        mod isa {
            use core::arch::x86_64::{$add, $load, $madd, $splat, $store, $vec, $zero};

            use super::super::lanes::Lanes;

            /// Lanes per vector.
            const W: usize = $w;
            /// Vectors per tile row.
            pub(super) const NV: usize = $nv;
            /// Rows per tile.
            pub(super) const ROWS: usize = $rows;

            /// A vector of `W` `i32` lanes.
            #[derive(Clone, Copy)]
            pub(super) struct V($vec);

            impl Lanes for V {
                const W: usize = W;

                #[inline(always)]
                fn zero() -> Self {
                    // SAFETY: the build enables the instruction set (the cfg
                    // of this instantiation).
                    V(unsafe { $zero() })
                }

                #[inline(always)]
                fn splat(w: u32) -> Self {
                    // SAFETY: as in `zero`.
                    V(unsafe { $splat(w as i32) })
                }

                #[inline(always)]
                fn load(x: &[u32]) -> Self {
                    let Ok(x) = <&[u32; W]>::try_from(x) else {
                        return Self::zero();
                    };
                    // SAFETY: `x` is one vector of readable bytes; the load
                    // has no alignment requirement; as in `zero`.
                    V(unsafe { $load(x.as_ptr().cast()) })
                }

                /// `self + a0 * b0 + a1 * b1` per lane, on the `i16` halves of each word.
                #[inline(always)]
                fn mac(self, a: Self, b: Self) -> Self {
                    // SAFETY: as in `zero`.
                    V(unsafe { $add(self.0, $madd(a.0, b.0)) })
                }

                #[inline(always)]
                fn store(self, out: &mut [i32]) {
                    let Ok(out) = <&mut [i32; W]>::try_from(out) else {
                        return;
                    };
                    // SAFETY: `out` is one vector of writable bytes; the store
                    // has no alignment requirement; as in `zero`.
                    unsafe { $store(out.as_mut_ptr().cast(), self.0) }
                }
            }
        }
    };
}

#[cfg(target_feature = "avx512bw")]
isa!(
    __m512i, lanes: 16, vectors: 2, rows: 4,
    _mm512_setzero_si512, _mm512_set1_epi32, _mm512_loadu_si512, _mm512_madd_epi16,
    _mm512_add_epi32, _mm512_storeu_si512
);

#[cfg(all(target_feature = "avx2", not(target_feature = "avx512bw")))]
isa!(
    __m256i, lanes: 8, vectors: 2, rows: 4,
    _mm256_setzero_si256, _mm256_set1_epi32, _mm256_loadu_si256, _mm256_madd_epi16,
    _mm256_add_epi32, _mm256_storeu_si256
);

// 16 registers: 3 x 4 accumulators.
#[cfg(not(target_feature = "avx2"))]
isa!(
    __m128i, lanes: 4, vectors: 4, rows: 3,
    _mm_setzero_si128, _mm_set1_epi32, _mm_loadu_si128, _mm_madd_epi16,
    _mm_add_epi32, _mm_storeu_si128
);

/// Rows per register tile.
const ROW_TILE: usize = isa::ROWS;
/// Columns per register tile.
const COL_TILE: usize = isa::NV * <isa::V as Lanes>::W;
const _: () = assert!(COL_TILE <= MAX_COL_TILE);

/// The tiled int8 sweep with this tile; sound on every x86-64 CPU the build
/// runs on (it uses only the build's own instruction set).
pub(crate) fn sweep(a: &[i8], b: &[i8], dim: usize, ws: &mut Split<'_>) {
    tiled::sweep::<Madd, ROW_TILE, COL_TILE>(a, b, dim, ws);
}

/// [`I8`] with the `pmaddwd` tile.
struct Madd;

impl Kernel for Madd {
    kernel::scores_of!(I8);
    kernel::dots_of!(I8);
    kernel::packing_of!(I8);

    /// One `pmaddwd` + `paddd` per row, panel vector and word group; any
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
        lanes::tile::<isa::V, { isa::NV }, R, C>(a, groups, panel, None)
    }
}
