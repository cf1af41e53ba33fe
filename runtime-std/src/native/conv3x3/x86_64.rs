//! AVX-512 and AVX2 tiles of the 3x3 convolution. A tile is two output
//! rows by [`super::layout::BLOCK`] channels by one or two vectors of
//! columns, held in registers over every input channel and tap; the
//! activation, and the 2x2 max pool where asked, are applied before the
//! store.
#![allow(unsafe_code)]

use std::arch::x86_64::*;
use std::ops::Range;

use super::layout::{Pass, BLOCK, PAIR};

/// f32 lanes of a 512-bit vector.
const L512: usize = 16;
/// f32 lanes of a 256-bit vector.
const L256: usize = 8;

/// AVX-512 form of [`super::scalar::conv`].
///
/// # Safety
/// The CPU supports AVX-512F; `job.src` holds `job.sl` with its zero
/// border and `job.dst` holds `job.dl`; the input width is a multiple of
/// 16; no other thread writes the rows of `job.dst` that `pairs` covers.
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn conv_avx512(job: &Pass<'_>, pairs: Range<usize>) {
    let wide = 2 * L512;
    for pair in pairs {
        for block in 0..job.conv.blocks() {
            let mut x = 0;
            while x + wide <= job.sl.width {
                tile512::<2>(job, block, pair, x);
                x += wide;
            }
            if x < job.sl.width {
                tile512::<1>(job, block, pair, x);
            }
        }
    }
}

#[inline]
#[target_feature(enable = "avx512f")]
unsafe fn tile512<const XV: usize>(job: &Pass<'_>, block: usize, pair: usize, x0: usize) {
    let stride = job.sl.stride;
    let y0 = pair * PAIR;
    // Flat, index-addressed arrays: LLVM keeps them in registers.
    let mut acc = [_mm512_setzero_ps(); BLOCK * PAIR * 2];
    job.for_each_tap(block, pair, x0, |at, wt| {
        let mut s = [_mm512_setzero_ps(); PAIR * 2];
        for r in 0..PAIR {
            for v in 0..XV {
                s[r * XV + v] = _mm512_loadu_ps(at.add(r * stride + v * L512));
            }
        }
        for b in 0..BLOCK {
            let wv = _mm512_set1_ps(*wt.add(b));
            for k in 0..PAIR * XV {
                acc[b * PAIR * XV + k] = _mm512_fmadd_ps(s[k], wv, acc[b * PAIR * XV + k]);
            }
        }
    });
    let slope = _mm512_set1_ps(job.act.slope);
    let act = |v: __m512| _mm512_max_ps(v, _mm512_mul_ps(v, slope));
    let even = _mm512_set_epi32(30, 28, 26, 24, 22, 20, 18, 16, 14, 12, 10, 8, 6, 4, 2, 0);
    let odd = _mm512_set_epi32(31, 29, 27, 25, 23, 21, 19, 17, 15, 13, 11, 9, 7, 5, 3, 1);
    // Constant indices only: a loop over the blocks here would make LLVM
    // keep `acc` in memory, storing every FMA result (measured 2.7x slower).
    each_block!(b => {
        let acc_b = |r: usize, v: usize| acc[(b * PAIR + r) * XV + v];
        let o = block * BLOCK + b;
        if o >= job.conv.outputs {
            // A padding lane of the last block.
        } else if job.pool {
            let bias = _mm512_set1_ps(job.conv.bias[o]);
            let m0 = _mm512_max_ps(acc_b(0, 0), acc_b(1, 0));
            let m1 = if XV == 2 {
                _mm512_max_ps(acc_b(0, XV - 1), acc_b(1, XV - 1))
            } else {
                m0
            };
            let m = _mm512_max_ps(
                _mm512_permutex2var_ps(m0, even, m1),
                _mm512_permutex2var_ps(m0, odd, m1),
            );
            let v = act(_mm512_add_ps(m, bias));
            let out = job
                .dst
                .add(job.dl.index(o, pair as isize, (x0 / 2) as isize));
            if XV == 2 {
                _mm512_storeu_ps(out, v);
            } else {
                _mm256_storeu_ps(out, _mm512_castps512_ps256(v));
            }
        } else {
            let bias = _mm512_set1_ps(job.conv.bias[o]);
            for r in 0..PAIR {
                for v in 0..XV {
                    let y = (y0 + r) as isize;
                    let out = job.dst.add(job.dl.index(o, y, (x0 + v * L512) as isize));
                    _mm512_storeu_ps(out, act(_mm512_add_ps(acc_b(r, v), bias)));
                }
            }
        }
    });
}

/// AVX2 + FMA form of [`super::scalar::conv`].
///
/// # Safety
/// The CPU supports AVX2 and FMA; otherwise as [`conv_avx512`], with
/// `sl.width` a multiple of 8.
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn conv_avx2(job: &Pass<'_>, pairs: Range<usize>) {
    for pair in pairs {
        for block in 0..job.conv.blocks() {
            for x in (0..job.sl.width).step_by(L256) {
                tile256(job, block, pair, x);
            }
        }
    }
}

#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn tile256(job: &Pass<'_>, block: usize, pair: usize, x0: usize) {
    let stride = job.sl.stride;
    let y0 = pair * PAIR;
    let mut acc = [[_mm256_setzero_ps(); PAIR]; BLOCK];
    job.for_each_tap(block, pair, x0, |at, wt| {
        let s0 = _mm256_loadu_ps(at);
        let s1 = _mm256_loadu_ps(at.add(stride));
        for (b, acc_b) in acc.iter_mut().enumerate() {
            let wv = _mm256_broadcast_ss(&*wt.add(b));
            acc_b[0] = _mm256_fmadd_ps(s0, wv, acc_b[0]);
            acc_b[1] = _mm256_fmadd_ps(s1, wv, acc_b[1]);
        }
    });
    let slope = _mm256_set1_ps(job.act.slope);
    let act = |v: __m256| _mm256_max_ps(v, _mm256_mul_ps(v, slope));
    let evens = _mm256_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6);
    each_block!(b => {
        let acc_b = &acc[b];
        let o = block * BLOCK + b;
        if o >= job.conv.outputs {
            // A padding lane of the last block.
        } else if job.pool {
            let bias = _mm256_set1_ps(job.conv.bias[o]);
            let m = _mm256_max_ps(acc_b[0], acc_b[1]);
            // Swap neighbours, keep each pair's maximum, gather the evens.
            let m = _mm256_max_ps(m, _mm256_permute_ps::<0b10_11_00_01>(m));
            let m = _mm256_permutevar8x32_ps(m, evens);
            let v = act(_mm256_add_ps(m, bias));
            let out = job
                .dst
                .add(job.dl.index(o, pair as isize, (x0 / 2) as isize));
            _mm_storeu_ps(out, _mm256_castps256_ps128(v));
        } else {
            let bias = _mm256_set1_ps(job.conv.bias[o]);
            for (r, &a) in acc_b.iter().enumerate() {
                let out = job.dst.add(job.dl.index(o, (y0 + r) as isize, x0 as isize));
                _mm256_storeu_ps(out, act(_mm256_add_ps(a, bias)));
            }
        }
    });
}
