//! The int8 register tile on x86-64 with `pmaddwd` (SSE2, AVX2 or
//! AVX-512BW, whichever the target enables; AVX-512 VNNI fuses the add).
//!
//! Every panel word holds two components of one column as `i16` halves, and
//! every packed row word two components of one row, so one `pmaddwd` of a
//! panel vector with a broadcast row word gives `x0 * b0 + x1 * b1` in each
//! 32-bit lane. LLVM does not find this from portable code (measured: it
//! emits scalar `imul` or `pmulld`). The intrinsics are `unsafe` to call
//! here; each wrapper states why it is sound.
#![allow(unsafe_code)]

use super::lanes_x86::{self, Lanes};
use super::tiled::RowWords;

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

            use super::super::lanes_x86::Lanes;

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
pub(super) const ROW_TILE: usize = isa::ROWS;
/// Columns per register tile.
pub(super) const COL_TILE: usize = isa::NV * <isa::V as Lanes>::W;

/// Scores of `R` packed rows against a panel of `C == COL_TILE` columns;
/// `None` for any other `C`.
#[inline(always)]
pub(super) fn tile<const R: usize, const C: usize>(
    a: &[RowWords; R],
    groups: usize,
    panel: &[u32],
) -> Option<[[i32; C]; R]> {
    if C != COL_TILE {
        return None;
    }
    Some(lanes_x86::tile::<isa::V, { isa::NV }, R, C>(
        a, groups, panel, None,
    ))
}
