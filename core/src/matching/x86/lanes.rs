//! The int8 register tile shared by the x86-64 kernels ([`super::i8_pmaddwd_build`],
//! [`super::i8_avx2_pmaddwd`], [`super::i8_avx2_pmaddubsw`], [`super::i8_avx512_vnni`]): `R` rows by `NV`
//! vectors of 32-bit lanes, one broadcast row word multiply-added into each
//! accumulator per word group. Each kernel supplies its vector type and its
//! multiply-add; [`Ymm`] is the AVX2 one.
#![allow(unsafe_code)]

use core::arch::x86_64::{
    __m256i, _mm256_add_epi32, _mm256_loadu_si256, _mm256_madd_epi16, _mm256_set1_epi32,
    _mm256_setzero_si256, _mm256_storeu_si256,
};

use crate::matching::kernel::{RowWords, PANEL_GROUPS};

/// 32-bit lanes of a 256-bit vector.
const YMM_LANES: usize = 8;

/// One vector of 32-bit lanes and the operations the tile needs. Every
/// method is `#[inline(always)]` in its impl. Its intrinsics are sound
/// because the build enables their instruction set ([`super::i8_pmaddwd_build`]) or
/// because they are only reached from the kernel's checked
/// `#[target_feature]` entry point (the others).
pub(super) trait Lanes: Copy {
    /// 32-bit lanes per vector.
    const W: usize;
    /// The zero vector.
    fn zero() -> Self;
    /// `w` in every lane.
    fn splat(w: u32) -> Self;
    /// `x` (exactly [`Self::W`] words; anything else loads zero).
    fn load(x: &[u32]) -> Self;
    /// The kernel's multiply-add of the packed words `a` and `b` into `self`.
    fn mac(self, a: Self, b: Self) -> Self;
    /// The lanes into `out` (exactly [`Self::W`] of them; anything else is
    /// left as it is).
    fn store(self, out: &mut [i32]);
}

/// Scores of `R` packed rows against a panel of `C == NV * V::W` columns over
/// `groups` word groups; the accumulators start at `start` (`C` words) or
/// at zero.
#[inline(always)]
pub(super) fn tile<V: Lanes, const NV: usize, const R: usize, const C: usize>(
    a: &[RowWords; R],
    groups: usize,
    panel: &[u32],
    start: Option<&[u32]>,
) -> [[i32; C]; R] {
    let mut init = [V::zero(); NV];
    if let Some(start) = start {
        for (v, w) in init.iter_mut().zip(start.chunks_exact(V::W)) {
            *v = V::load(w);
        }
    }
    let mut acc = [init; R];
    for (k, bk) in (0..PANEL_GROUPS).zip(panel.chunks_exact(C)).take(groups) {
        let mut bv = [V::zero(); NV];
        for (v, w) in bv.iter_mut().zip(bk.chunks_exact(V::W)) {
            *v = V::load(w);
        }
        for (acc_r, row) in acc.iter_mut().zip(a.iter()) {
            let x = V::splat(row[k]);
            for (o, &v) in acc_r.iter_mut().zip(bv.iter()) {
                *o = o.mac(x, v);
            }
        }
    }
    let mut out = [[0i32; C]; R];
    for (out_r, acc_r) in out.iter_mut().zip(acc.iter()) {
        for (o, &v) in out_r.chunks_exact_mut(V::W).zip(acc_r.iter()) {
            v.store(o);
        }
    }
    out
}

/// A 256-bit vector of eight `i32` lanes, multiply-added with `vpmaddwd`:
/// the vector of [`super::i8_avx2_pmaddwd`]'s tile, whose zero, splat and load
/// [`super::i8_avx2_pmaddubsw`] reuses. Only reached from those kernels' checked
/// AVX2 entry points.
#[derive(Clone, Copy)]
pub(super) struct Ymm(pub(super) __m256i);

impl Lanes for Ymm {
    const W: usize = YMM_LANES;

    #[inline(always)]
    fn zero() -> Self {
        // SAFETY: only reached from `sweep`, compiled for AVX2, which the
        // caller of `sweep` has checked (the kernels using `Ymm` are
        // private to their modules).
        Ymm(unsafe { _mm256_setzero_si256() })
    }

    #[inline(always)]
    fn splat(w: u32) -> Self {
        // SAFETY: only reached from `sweep` (AVX2 checked).
        Ymm(unsafe { _mm256_set1_epi32(w as i32) })
    }

    #[inline(always)]
    fn load(x: &[u32]) -> Self {
        let Ok(x) = <&[u32; YMM_LANES]>::try_from(x) else {
            return Self::zero();
        };
        // SAFETY: `x` is 32 readable bytes and the load has no alignment
        // requirement; only reached from `sweep` (AVX2 checked).
        Ymm(unsafe { _mm256_loadu_si256(x.as_ptr().cast()) })
    }

    /// `self + a0 * b0 + a1 * b1` per lane, on the `i16` halves of each word.
    #[inline(always)]
    fn mac(self, a: Self, b: Self) -> Self {
        // SAFETY: only reached from `sweep` (AVX2 checked).
        Ymm(unsafe { _mm256_add_epi32(self.0, _mm256_madd_epi16(a.0, b.0)) })
    }

    #[inline(always)]
    fn store(self, out: &mut [i32]) {
        let Ok(out) = <&mut [i32; YMM_LANES]>::try_from(out) else {
            return;
        };
        // SAFETY: `out` is 32 writable bytes and the store has no alignment
        // requirement; only reached from `sweep` (AVX2 checked).
        unsafe { _mm256_storeu_si256(out.as_mut_ptr().cast(), self.0) }
    }
}
