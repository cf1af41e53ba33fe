//! The column bests of one score tile with 256-bit compares and blends:
//! `i32` scores with AVX2, `f32` scores with AVX.
//!
//! LLVM keeps the portable update (`kernel::offer_cols`) as one
//! compare and branch per score. Here the tile's rows are first reduced in
//! registers (rows in ascending order, a strictly greater score wins, so
//! ties keep the lowest row, as in the portable form; an f32 NaN never
//! wins, its compares being false, and one in the first row is made `-inf`
//! so that it does not block the rows after it), and each column vector
//! meets its stored best once.
#![allow(unsafe_code)]

use core::arch::x86_64::{
    __m256, __m256i, _mm256_blendv_epi8, _mm256_blendv_ps, _mm256_castsi256_ps, _mm256_cmp_ps,
    _mm256_cmpgt_epi32, _mm256_loadu_ps, _mm256_loadu_si256, _mm256_max_epi32, _mm256_set1_epi32,
    _mm256_set1_ps, _mm256_storeu_ps, _mm256_storeu_si256, _CMP_GT_OQ, _CMP_ORD_Q,
};

use crate::matching::kernel::{offer_rows, Kernel};

/// 32-bit lanes per 256-bit vector.
const LANES: usize = 8;

/// A score type whose "strictly greater" has a 256-bit form, in that
/// type's own register domain (integer or float), so no value crosses
/// domains. Scores and row indices both live in [`Gt8::V`]. The methods are
/// only reached from [`offer`], whose caller guarantees the instruction set.
///
/// # Safety
/// Every method needs the instruction set of its impl enabled in the caller;
/// `load` and `store` need 8 readable (writable) 4-byte elements at `p`.
pub(super) trait Gt8: Copy {
    /// Eight 32-bit lanes.
    type V: Copy;
    /// Loads eight lanes.
    unsafe fn load(p: *const u32) -> Self::V;
    /// Stores eight lanes.
    unsafe fn store(p: *mut u32, v: Self::V);
    /// `i` in every lane.
    unsafe fn splat(i: u32) -> Self::V;
    /// Lanes where `x > y`, all ones.
    unsafe fn gt(x: Self::V, y: Self::V) -> Self::V;
    /// `y` where `mask` is set, else `x`.
    unsafe fn blend(x: Self::V, y: Self::V, mask: Self::V) -> Self::V;
    /// A tile's first row as the start of its reduction: as it is, or with
    /// every lane that can never win (an f32 NaN) made the worst score, so
    /// that the rows after it still compete.
    unsafe fn first(x: Self::V) -> Self::V {
        x
    }
    /// The greater of `x` and `y` per lane, where `mask = gt(y, x)`.
    unsafe fn top(x: Self::V, y: Self::V, mask: Self::V) -> Self::V {
        Self::blend(x, y, mask)
    }
}

impl Gt8 for i32 {
    type V = __m256i;

    #[inline(always)]
    unsafe fn load(p: *const u32) -> __m256i {
        _mm256_loadu_si256(p.cast())
    }

    #[inline(always)]
    unsafe fn store(p: *mut u32, v: __m256i) {
        _mm256_storeu_si256(p.cast(), v)
    }

    #[inline(always)]
    unsafe fn splat(i: u32) -> __m256i {
        _mm256_set1_epi32(i as i32)
    }

    /// `vpcmpgtd`: AVX2.
    #[inline(always)]
    unsafe fn gt(x: __m256i, y: __m256i) -> __m256i {
        _mm256_cmpgt_epi32(x, y)
    }

    #[inline(always)]
    unsafe fn blend(x: __m256i, y: __m256i, mask: __m256i) -> __m256i {
        _mm256_blendv_epi8(x, y, mask)
    }

    /// `vpmaxsd`, off the compare's critical path.
    #[inline(always)]
    unsafe fn top(x: __m256i, y: __m256i, _mask: __m256i) -> __m256i {
        _mm256_max_epi32(x, y)
    }
}

impl Gt8 for f32 {
    type V = __m256;

    #[inline(always)]
    unsafe fn load(p: *const u32) -> __m256 {
        _mm256_loadu_ps(p.cast())
    }

    #[inline(always)]
    unsafe fn store(p: *mut u32, v: __m256) {
        _mm256_storeu_ps(p.cast(), v)
    }

    #[inline(always)]
    unsafe fn splat(i: u32) -> __m256 {
        _mm256_castsi256_ps(_mm256_set1_epi32(i as i32))
    }

    /// `vcmpps` ordered greater-than: AVX; false for NaN.
    #[inline(always)]
    unsafe fn gt(x: __m256, y: __m256) -> __m256 {
        _mm256_cmp_ps::<_CMP_GT_OQ>(x, y)
    }

    #[inline(always)]
    unsafe fn blend(x: __m256, y: __m256, mask: __m256) -> __m256 {
        _mm256_blendv_ps(x, y, mask)
    }

    /// NaN lanes become `-inf`, which, like NaN, never beats a stored best.
    #[inline(always)]
    unsafe fn first(x: __m256) -> __m256 {
        _mm256_blendv_ps(
            _mm256_set1_ps(f32::NEG_INFINITY),
            x,
            _mm256_cmp_ps::<_CMP_ORD_Q>(x, x),
        )
    }
}

/// Lanes `v * 8..` of `x`, as `S`'s vector.
///
/// # Safety
/// As [`Gt8`]; `x` holds at least `(v + 1) * 8` 4-byte elements (the
/// caller's `C` is a multiple of 8).
#[inline(always)]
unsafe fn load<S: Gt8, T>(x: &[T], v: usize) -> S::V {
    debug_assert!(x.len() >= (v + 1) * LANES && core::mem::size_of::<T>() == 4);
    S::load(x.as_ptr().add(v * LANES).cast())
}

/// Stores `y` into lanes `v * 8..` of `x`.
///
/// # Safety
/// As [`load`].
#[inline(always)]
unsafe fn store<S: Gt8>(x: &mut [u32], v: usize, y: S::V) {
    debug_assert!(x.len() >= (v + 1) * LANES);
    S::store(x.as_mut_ptr().add(v * LANES), y)
}

/// Offers rows `i0..i0 + R` of the tile `s` to the column bests `best`
/// (scores as bits) and `idx`. Returns `false`, doing nothing, for a `C`
/// that is not a multiple of eight lanes.
///
/// # Safety
/// Only to be inlined into a function compiled with the instruction set of
/// `S`'s [`Gt8`] impl (and AVX) on a CPU that has it.
#[inline(always)]
unsafe fn offer_tile_cols<S: Gt8, const R: usize, const C: usize>(
    s: &[[S; C]; R],
    best: &mut [u32; C],
    idx: &mut [u32; C],
    i0: usize,
) -> bool {
    if !C.is_multiple_of(LANES) || R == 0 {
        return false;
    }
    for v in 0..C / LANES {
        let mut top = S::first(load::<S, S>(&s[0], v));
        let mut row = S::splat(i0 as u32);
        for (r, srow) in s.iter().enumerate().skip(1) {
            let x = load::<S, S>(srow, v);
            let gt = S::gt(x, top);
            top = S::top(top, x, gt);
            row = S::blend(row, S::splat((i0 + r) as u32), gt);
        }
        let old = load::<S, u32>(best, v);
        let gt = S::gt(top, old);
        let old_idx = load::<S, u32>(idx, v);
        store::<S>(best, v, S::top(old, top, gt));
        store::<S>(idx, v, S::blend(old_idx, row, gt));
    }
    true
}

/// [`Kernel::offer_tile_cols`] with 256-bit vectors, or the portable update
/// for tile shapes they do not cover.
///
/// # Safety
/// As [`offer_tile_cols`].
#[inline(always)]
pub(super) unsafe fn offer<K, const R: usize, const C: usize>(
    s: &[[K::Score; C]; R],
    best: &mut [u32; C],
    idx: &mut [u32; C],
    i0: usize,
) where
    K: Kernel,
    K::Score: Gt8,
{
    if !offer_tile_cols(s, best, idx, i0) {
        offer_rows::<K, R, C>(s, best, idx, i0);
    }
}

/// Inside the `impl Kernel` of a kernel private to its module whose only
/// caller is its checked `#[target_feature]` entry point (AVX for `f32`
/// scores, AVX2 for `i32`): [`Kernel::offer_tile_cols`] through [`offer`].
macro_rules! vector_cols {
    () => {
        /// With 256-bit compares and blends ([`super::cols`]).
        #[inline(always)]
        fn offer_tile_cols<const R: usize, const C: usize>(
            s: &[[Self::Score; C]; R],
            best: &mut [u32; C],
            idx: &mut [u32; C],
            i0: usize,
        ) {
            // SAFETY: only reached from the kernel's checked entry point,
            // into which it is inlined, and that enables the instruction
            // set of `Self::Score`'s `Gt8` impl.
            unsafe { super::cols::offer::<Self, R, C>(s, best, idx, i0) }
        }
    };
}
pub(super) use vector_cols;
