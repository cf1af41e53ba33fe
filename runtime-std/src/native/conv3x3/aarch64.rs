//! The NEON tile of the 3x3 convolution (every aarch64 CPU has NEON): two
//! output rows by [`super::layout::BLOCK`] channels by eight columns.
#![allow(unsafe_code)]

use std::arch::aarch64::*;
use std::ops::Range;

use super::layout::{Pass, BLOCK, PAIR};

/// f32 lanes of a NEON vector.
const LANES: usize = 4;
/// Vectors of columns per tile.
const VECTORS: usize = 2;

/// NEON form of [`super::scalar::conv`].
///
/// # Safety
/// `job.src` holds `job.sl` with its zero border and `job.dst` holds
/// `job.dl`; the input width is a multiple of 8; no other thread writes the
/// rows of `job.dst` that `pairs` covers.
pub(super) unsafe fn conv_neon(job: &Pass<'_>, pairs: Range<usize>) {
    let Pass {
        sl,
        conv,
        dst,
        dl,
        act,
        pool,
        ..
    } = *job;
    let stride = sl.stride;
    for pair in pairs {
        let y0 = pair * PAIR;
        for block in 0..conv.blocks() {
            for x0 in (0..sl.width).step_by(LANES * VECTORS) {
                let mut acc = [[[vdupq_n_f32(0.0); VECTORS]; PAIR]; BLOCK];
                job.for_each_tap(block, pair, x0, |at, wt| {
                    let s = [
                        [vld1q_f32(at), vld1q_f32(at.add(LANES))],
                        [vld1q_f32(at.add(stride)), vld1q_f32(at.add(stride + LANES))],
                    ];
                    for (b, acc_b) in acc.iter_mut().enumerate() {
                        let wv = vld1q_dup_f32(wt.add(b));
                        for (acc_r, s_r) in acc_b.iter_mut().zip(&s) {
                            for (a, &sv) in acc_r.iter_mut().zip(s_r) {
                                *a = vfmaq_f32(*a, sv, wv);
                            }
                        }
                    }
                });
                let slope = vdupq_n_f32(act.slope);
                let act = |v: float32x4_t| vmaxq_f32(v, vmulq_f32(v, slope));
                each_block!(b => {
                    let acc_b = &acc[b];
                    let o = block * BLOCK + b;
                    if o >= conv.outputs {
                        // A padding lane of the last block.
                    } else if pool {
                        let bias = vdupq_n_f32(conv.bias[o]);
                        let m0 = vmaxq_f32(acc_b[0][0], acc_b[1][0]);
                        let m1 = vmaxq_f32(acc_b[0][1], acc_b[1][1]);
                        let m = vpmaxq_f32(m0, m1);
                        let v = act(vaddq_f32(m, bias));
                        vst1q_f32(dst.add(dl.index(o, pair as isize, (x0 / 2) as isize)), v);
                    } else {
                        let bias = vdupq_n_f32(conv.bias[o]);
                        for (r, acc_r) in acc_b.iter().enumerate() {
                            for (v, &a) in acc_r.iter().enumerate() {
                                let y = (y0 + r) as isize;
                                let out = dst.add(dl.index(o, y, (x0 + v * LANES) as isize));
                                vst1q_f32(out, act(vaddq_f32(a, bias)));
                            }
                        }
                    }
                });
            }
        }
    }
}
