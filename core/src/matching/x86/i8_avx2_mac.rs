//! The two multiply-add loops of the AVX2 `vpmaddubsw` tile
//! ([`super::i8_avx2_pmaddubsw`], whose module docs give the forms and why
//! they are exact): `R` rows by `NV` vectors of eight columns, `i16`
//! accumulators in registers, widened to `i32` at the end.
//!
//! Only reached from that kernel's checked AVX2 entry point, into which
//! they are inlined: the soundness argument of every intrinsic below.
#![allow(unsafe_code)]

use core::arch::x86_64::{
    __m256i, _mm256_abs_epi8, _mm256_add_epi16, _mm256_madd_epi16, _mm256_maddubs_epi16,
    _mm256_set1_epi16, _mm256_sign_epi8,
};

use super::lanes::{Lanes, Ymm};
use crate::matching::kernel::RowWords;
use crate::DESCRIPTOR_DIM;

/// Added to every row component of the biased form (which needs every
/// component in `-BIAS..BIAS`), making it an unsigned byte of at most 127.
pub(super) const BIAS: i8 = 64;
/// 32-bit lanes per 256-bit vector.
const LANES: usize = 8;
/// Word groups of a 64-component descriptor, the common case, for which
/// the loops are compiled with a constant trip count.
const DESCRIPTOR_GROUPS: usize = DESCRIPTOR_DIM / 4;

/// The biased form: per word group and row, the biased row word (at
/// `biased + k` in the packed row) is broadcast, and per panel vector one
/// `vpmaddubsw` and one `vpaddw` add its products to the accumulators,
/// which start at `start` (one word per column). `None` if a row, the panel
/// or `start` is shorter than that.
#[inline(always)]
pub(super) fn biased<const R: usize, const NV: usize>(
    a: &[RowWords; R],
    biased: usize,
    groups: usize,
    panel: &[u32],
    start: &[u32],
) -> Option<[[__m256i; NV]; R]> {
    let mut words = [[0u32; 0].as_slice(); R];
    for (w, row) in words.iter_mut().zip(a.iter()) {
        *w = row.get(biased..biased + groups)?;
    }
    if panel.len() < groups * NV * LANES || start.len() < NV * LANES {
        return None;
    }
    let mut init = [Ymm::zero().0; NV];
    for (v, w) in init.iter_mut().zip(start.chunks_exact(LANES)) {
        *v = Ymm::load(w).0;
    }
    let mut acc = [init; R];
    if groups == DESCRIPTOR_GROUPS {
        biased_loop::<R, NV>(&mut acc, &words, DESCRIPTOR_GROUPS, panel);
    } else {
        biased_loop::<R, NV>(&mut acc, &words, groups, panel);
    }
    Some(widen(acc))
}

/// The word groups of [`biased`]: `words[r][k]` (`groups` of them, checked
/// by the caller) against the panel's word group `k`.
#[inline(always)]
fn biased_loop<const R: usize, const NV: usize>(
    acc: &mut [[__m256i; NV]; R],
    words: &[&[u32]; R],
    groups: usize,
    panel: &[u32],
) {
    for (k, bk) in panel.chunks_exact(NV * LANES).enumerate().take(groups) {
        let bv = vectors::<NV>(bk);
        for (acc_r, w) in acc.iter_mut().zip(words.iter()) {
            let x = Ymm::splat(w.get(k).copied().unwrap_or(0)).0;
            for (o, &y) in acc_r.iter_mut().zip(bv.iter()) {
                // SAFETY: AVX2, checked by the caller of the entry point.
                *o = unsafe { _mm256_add_epi16(*o, _mm256_maddubs_epi16(x, y)) };
            }
        }
    }
}

/// The signed form: per word group and row, the signed row word is
/// broadcast and its magnitudes taken (`vpabsb`); per panel vector
/// `vpsignb` gives the panel bytes the row's signs, and one `vpmaddubsw`
/// and one `vpaddw` add the products to the accumulators, which start at 0.
#[inline(always)]
pub(super) fn signed<const R: usize, const NV: usize>(
    a: &[RowWords; R],
    groups: usize,
    panel: &[u32],
) -> [[__m256i; NV]; R] {
    let mut acc = [[Ymm::zero().0; NV]; R];
    for (k, bk) in panel.chunks_exact(NV * LANES).take(groups).enumerate() {
        let bv = vectors::<NV>(bk);
        for (acc_r, row) in acc.iter_mut().zip(a.iter()) {
            let signs = Ymm::splat(row.get(k).copied().unwrap_or(0)).0;
            // SAFETY: AVX2, checked by the caller of the entry point.
            let magnitudes = unsafe { _mm256_abs_epi8(signs) };
            for (o, &y) in acc_r.iter_mut().zip(bv.iter()) {
                // SAFETY: as above.
                *o = unsafe {
                    _mm256_add_epi16(
                        *o,
                        _mm256_maddubs_epi16(magnitudes, _mm256_sign_epi8(y, signs)),
                    )
                };
            }
        }
    }
    widen(acc)
}

/// One word group of a panel (`8 NV` words) as `NV` vectors.
#[inline(always)]
fn vectors<const NV: usize>(bk: &[u32]) -> [__m256i; NV] {
    let mut bv = [Ymm::zero().0; NV];
    for (v, w) in bv.iter_mut().zip(bk.chunks_exact(LANES)) {
        *v = Ymm::load(w).0;
    }
    bv
}

/// Each lane's two `i16` halves summed into one `i32` (`vpmaddwd` with ones).
#[inline(always)]
fn widen<const R: usize, const NV: usize>(mut acc: [[__m256i; NV]; R]) -> [[__m256i; NV]; R] {
    // SAFETY: AVX2, checked by the caller of the entry point.
    let ones = unsafe { _mm256_set1_epi16(1) };
    for acc_r in acc.iter_mut() {
        for o in acc_r.iter_mut() {
            // SAFETY: as above.
            *o = unsafe { _mm256_madd_epi16(*o, ones) };
        }
    }
    acc
}
