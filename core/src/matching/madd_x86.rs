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

#[cfg(target_feature = "avx512bw")]
mod isa {
    use core::arch::x86_64::{
        __m512i, _mm512_add_epi32, _mm512_loadu_si512, _mm512_madd_epi16, _mm512_set1_epi32,
        _mm512_setzero_si512, _mm512_storeu_si512,
    };

    use super::super::lanes_x86::Lanes;

    /// Lanes per vector.
    const W: usize = 16;
    /// Vectors per tile row.
    pub(super) const NV: usize = 2;
    /// Rows per tile.
    pub(super) const ROWS: usize = 4;

    /// A vector of 16 `i32` lanes.
    #[derive(Clone, Copy)]
    pub(super) struct V(__m512i);

    impl Lanes for V {
        const W: usize = W;

        #[inline(always)]
        fn zero() -> Self {
            // SAFETY: the target enables avx512bw (this module's cfg).
            V(unsafe { _mm512_setzero_si512() })
        }

        #[inline(always)]
        fn splat(w: u32) -> Self {
            // SAFETY: the target enables avx512bw.
            V(unsafe { _mm512_set1_epi32(w as i32) })
        }

        #[inline(always)]
        fn load(x: &[u32]) -> Self {
            let Ok(x) = <&[u32; W]>::try_from(x) else {
                return Self::zero();
            };
            // SAFETY: `x` is 64 readable bytes; the load has no alignment
            // requirement, and the target enables the instruction set.
            V(unsafe { _mm512_loadu_si512(x.as_ptr().cast()) })
        }

        /// `self + a0 * b0 + a1 * b1` per lane, on the `i16` halves of each word.
        #[inline(always)]
        fn mac(self, a: Self, b: Self) -> Self {
            // SAFETY: the target enables avx512bw.
            V(unsafe { _mm512_add_epi32(self.0, _mm512_madd_epi16(a.0, b.0)) })
        }

        #[inline(always)]
        fn store(self, out: &mut [i32]) {
            let Ok(out) = <&mut [i32; W]>::try_from(out) else {
                return;
            };
            // SAFETY: `out` is 64 writable bytes; the store has no alignment
            // requirement, and the target enables the instruction set.
            unsafe { _mm512_storeu_si512(out.as_mut_ptr().cast(), self.0) }
        }
    }
}

#[cfg(all(target_feature = "avx2", not(target_feature = "avx512bw")))]
mod isa {
    use core::arch::x86_64::{
        __m256i, _mm256_add_epi32, _mm256_loadu_si256, _mm256_madd_epi16, _mm256_set1_epi32,
        _mm256_setzero_si256, _mm256_storeu_si256,
    };

    use super::super::lanes_x86::Lanes;

    /// Lanes per vector.
    const W: usize = 8;
    /// Vectors per tile row.
    pub(super) const NV: usize = 2;
    /// Rows per tile.
    pub(super) const ROWS: usize = 4;

    /// A vector of 8 `i32` lanes.
    #[derive(Clone, Copy)]
    pub(super) struct V(__m256i);

    impl Lanes for V {
        const W: usize = W;

        #[inline(always)]
        fn zero() -> Self {
            // SAFETY: the target enables avx2 (this module's cfg).
            V(unsafe { _mm256_setzero_si256() })
        }

        #[inline(always)]
        fn splat(w: u32) -> Self {
            // SAFETY: the target enables avx2.
            V(unsafe { _mm256_set1_epi32(w as i32) })
        }

        #[inline(always)]
        fn load(x: &[u32]) -> Self {
            let Ok(x) = <&[u32; W]>::try_from(x) else {
                return Self::zero();
            };
            // SAFETY: `x` is 32 readable bytes; the load has no alignment
            // requirement, and the target enables the instruction set.
            V(unsafe { _mm256_loadu_si256(x.as_ptr().cast()) })
        }

        /// `self + a0 * b0 + a1 * b1` per lane, on the `i16` halves of each word.
        #[inline(always)]
        fn mac(self, a: Self, b: Self) -> Self {
            // SAFETY: the target enables avx2.
            V(unsafe { _mm256_add_epi32(self.0, _mm256_madd_epi16(a.0, b.0)) })
        }

        #[inline(always)]
        fn store(self, out: &mut [i32]) {
            let Ok(out) = <&mut [i32; W]>::try_from(out) else {
                return;
            };
            // SAFETY: `out` is 32 writable bytes; the store has no alignment
            // requirement, and the target enables the instruction set.
            unsafe { _mm256_storeu_si256(out.as_mut_ptr().cast(), self.0) }
        }
    }
}

#[cfg(not(target_feature = "avx2"))]
mod isa {
    use core::arch::x86_64::{
        __m128i, _mm_add_epi32, _mm_loadu_si128, _mm_madd_epi16, _mm_set1_epi32, _mm_setzero_si128,
        _mm_storeu_si128,
    };

    use super::super::lanes_x86::Lanes;

    /// Lanes per vector.
    const W: usize = 4;
    /// Vectors per tile row (16 registers: 12 accumulators).
    pub(super) const NV: usize = 4;
    /// Rows per tile.
    pub(super) const ROWS: usize = 3;

    /// A vector of 4 `i32` lanes.
    #[derive(Clone, Copy)]
    pub(super) struct V(__m128i);

    impl Lanes for V {
        const W: usize = W;

        #[inline(always)]
        fn zero() -> Self {
            // SAFETY: the target enables sse2 (this module's cfg).
            V(unsafe { _mm_setzero_si128() })
        }

        #[inline(always)]
        fn splat(w: u32) -> Self {
            // SAFETY: the target enables sse2.
            V(unsafe { _mm_set1_epi32(w as i32) })
        }

        #[inline(always)]
        fn load(x: &[u32]) -> Self {
            let Ok(x) = <&[u32; W]>::try_from(x) else {
                return Self::zero();
            };
            // SAFETY: `x` is 16 readable bytes; the load has no alignment
            // requirement, and the target enables the instruction set.
            V(unsafe { _mm_loadu_si128(x.as_ptr().cast()) })
        }

        /// `self + a0 * b0 + a1 * b1` per lane, on the `i16` halves of each word.
        #[inline(always)]
        fn mac(self, a: Self, b: Self) -> Self {
            // SAFETY: the target enables sse2.
            V(unsafe { _mm_add_epi32(self.0, _mm_madd_epi16(a.0, b.0)) })
        }

        #[inline(always)]
        fn store(self, out: &mut [i32]) {
            let Ok(out) = <&mut [i32; W]>::try_from(out) else {
                return;
            };
            // SAFETY: `out` is 16 writable bytes; the store has no alignment
            // requirement, and the target enables the instruction set.
            unsafe { _mm_storeu_si128(out.as_mut_ptr().cast(), self.0) }
        }
    }
}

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
