//! The column bests of one `i32` score tile with AVX2 compares and blends.
//!
//! LLVM keeps the portable update ([`super::tiled`]'s `offer_cols`) as one
//! compare and branch per score. Here the tile's rows are first reduced in
//! registers (rows in ascending order, a strictly greater score wins, so
//! ties keep the lowest row, as in the portable form), and each column
//! vector meets its stored best once.
#![allow(unsafe_code)]

use core::arch::x86_64::{
    __m256i, _mm256_blendv_epi8, _mm256_cmpgt_epi32, _mm256_loadu_si256, _mm256_max_epi32,
    _mm256_set1_epi32, _mm256_storeu_si256,
};

use super::sweep::Kernel;
use super::tiled;

/// 32-bit lanes per 256-bit vector.
const LANES: usize = 8;

/// Loads lanes `v * 8..` of `x` (`C` is a multiple of [`LANES`]).
///
/// # Safety
/// AVX2 must be enabled in the caller (see [`offer_tile_cols`]).
#[inline(always)]
unsafe fn load<T>(x: &[T], v: usize) -> __m256i {
    debug_assert!(x.len() >= (v + 1) * LANES && core::mem::size_of::<T>() == 4);
    _mm256_loadu_si256(x.as_ptr().add(v * LANES).cast())
}

/// Stores `y` into lanes `v * 8..` of `x`.
///
/// # Safety
/// As [`load`].
#[inline(always)]
unsafe fn store<T>(x: &mut [T], v: usize, y: __m256i) {
    debug_assert!(x.len() >= (v + 1) * LANES && core::mem::size_of::<T>() == 4);
    _mm256_storeu_si256(x.as_mut_ptr().add(v * LANES).cast(), y)
}

/// Offers rows `i0..i0 + R` of the tile `s` to the column bests `best`
/// (scores as `i32` bits) and `idx`. Returns `false`, doing nothing, for a
/// `C` that is not a multiple of eight lanes.
///
/// # Safety
/// Only to be inlined into a function compiled with AVX2 on a CPU that has
/// it (the kernels' checked `#[target_feature]` entry points).
#[inline(always)]
unsafe fn offer_tile_cols<const R: usize, const C: usize>(
    s: &[[i32; C]; R],
    best: &mut [u32; C],
    idx: &mut [u32; C],
    i0: usize,
) -> bool {
    if !C.is_multiple_of(LANES) || R == 0 {
        return false;
    }
    for v in 0..C / LANES {
        let mut top = load(&s[0], v);
        let mut row = _mm256_set1_epi32(i0 as i32);
        for (r, srow) in s.iter().enumerate().skip(1) {
            let x = load(srow, v);
            let gt = _mm256_cmpgt_epi32(x, top);
            top = _mm256_max_epi32(top, x);
            row = _mm256_blendv_epi8(row, _mm256_set1_epi32((i0 + r) as i32), gt);
        }
        let old = load(best, v);
        let gt = _mm256_cmpgt_epi32(top, old);
        store(best, v, _mm256_max_epi32(old, top));
        let old_idx = load(idx, v);
        store(idx, v, _mm256_blendv_epi8(old_idx, row, gt));
    }
    true
}

/// [`Kernel::offer_tile_cols`] for an `i32` kernel: the vector update, or
/// the portable one for tile shapes it does not cover.
///
/// # Safety
/// As [`offer_tile_cols`].
#[inline(always)]
pub(super) unsafe fn offer<K: Kernel<Score = i32>, const R: usize, const C: usize>(
    s: &[[i32; C]; R],
    best: &mut [u32; C],
    idx: &mut [u32; C],
    i0: usize,
) {
    if !offer_tile_cols(s, best, idx, i0) {
        for (r, srow) in s.iter().enumerate() {
            tiled::offer_cols::<K>(srow, best, idx, i0 + r);
        }
    }
}
