//! The lifting's dense layers, `y = act(x W + b) (+ y)` over the rows of a
//! row-major matrix, with a register tile per kernel family: rows by
//! outputs of accumulators, every weight vector loaded once per input and
//! tile and every input value broadcast once, sized to each family's
//! register file:
//!
//! | family | tile | accumulators |
//! |---|---|---|
//! | AVX-512F | 8 x 32 | 16 of 32 zmm |
//! | AVX2 + FMA | 6 x 16 | 12 of 16 ymm |
//! | NEON | 6 x 16 | 24 of 32 q |
//! | plain Rust | 4 x 8 | (the definition the others are tested against) |
#![allow(unsafe_code)]

use std::ops::Range;

use crate::native::conv3x3::Isa;

/// A dense layer: `outputs` values from `inputs`, with the weights kept as
/// ONNX's MatMul keeps them (`inputs x outputs`, row-major).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Linear {
    /// Values each output reads.
    pub inputs: usize,
    /// Values made.
    pub outputs: usize,
    /// `inputs x outputs`.
    pub weights: Vec<f32>,
    /// One per output.
    pub bias: Vec<f32>,
}

impl Linear {
    /// A layer of these shapes; `None` when the lengths disagree, a count
    /// is zero, or `outputs` is not a whole number of the widest tile.
    pub fn new(inputs: usize, outputs: usize, weights: Vec<f32>, bias: Vec<f32>) -> Option<Self> {
        let ok = inputs > 0
            && outputs.is_multiple_of(WIDEST)
            && outputs > 0
            && weights.len() == inputs * outputs
            && bias.len() == outputs;
        ok.then_some(Self {
            inputs,
            outputs,
            weights,
            bias,
        })
    }
}

/// Outputs of the widest tile: every layer's output count is a multiple.
pub(crate) const WIDEST: usize = 32;

/// What a layer does with its result.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Store {
    /// `y = x W + b`.
    Plain,
    /// `y = max(x W + b, 0)`.
    Relu,
    /// `y += x W + b` (a residual connection).
    Add,
}

/// A row-major matrix: its first value and the floats from one row to the
/// next (at least its width).
#[derive(Clone, Copy)]
pub(crate) struct Rows<P> {
    pub at: P,
    pub stride: usize,
}

/// One layer over rows `rows` of `x` (`lin.inputs` values per row) into
/// the same rows of `y` (`lin.outputs` values per row).
///
/// # Safety
/// `x` and `y` hold rows `..rows.end` of their widths; `isa` runs on this
/// CPU; no other thread touches these rows of `y`, and they do not overlap
/// the rows of `x`.
pub(crate) unsafe fn linear(
    isa: Isa,
    lin: &Linear,
    x: Rows<*const f32>,
    y: Rows<*mut f32>,
    rows: Range<usize>,
    store: Store,
) {
    debug_assert!(x.stride >= lin.inputs && y.stride >= lin.outputs);
    let job = Job { lin, x, y, store };
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => x86::avx512(&job, rows),
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => x86::avx2(&job, rows),
        #[cfg(target_arch = "aarch64")]
        Isa::Neon => arm::neon(&job, rows),
        Isa::Scalar => job.rows(rows),
    }
}

/// One layer's call over raw buffers.
struct Job<'a> {
    lin: &'a Linear,
    x: Rows<*const f32>,
    y: Rows<*mut f32>,
    store: Store,
}

impl Job<'_> {
    /// The plain-Rust definition: rows `rows`, four at a time, eight
    /// outputs at a time.
    unsafe fn rows(&self, rows: Range<usize>) {
        /// Rows of a tile.
        const R: usize = 4;
        /// Outputs of a tile.
        const C: usize = 8;
        let mut r = rows.start;
        while r + R <= rows.end {
            self.band::<R, C>(r);
            r += R;
        }
        while r < rows.end {
            self.band::<1, C>(r);
            r += 1;
        }
    }

    /// Rows `r0..r0 + R`, every output, `C` at a time.
    unsafe fn band<const R: usize, const C: usize>(&self, r0: usize) {
        let Linear {
            inputs, outputs, ..
        } = *self.lin;
        let (w, b) = (self.lin.weights.as_ptr(), self.lin.bias.as_ptr());
        for o0 in (0..outputs).step_by(C) {
            let mut acc = [[0.0f32; C]; R];
            for row in &mut acc {
                for (j, a) in row.iter_mut().enumerate() {
                    *a = *b.add(o0 + j);
                }
            }
            for k in 0..inputs {
                let wk = w.add(k * outputs + o0);
                for (r, row) in acc.iter_mut().enumerate() {
                    let xv = *self.x.at.add((r0 + r) * self.x.stride + k);
                    for (j, a) in row.iter_mut().enumerate() {
                        *a += xv * *wk.add(j);
                    }
                }
            }
            for (r, row) in acc.iter().enumerate() {
                let out = self.y.at.add((r0 + r) * self.y.stride + o0);
                for (j, &a) in row.iter().enumerate() {
                    let at = out.add(j);
                    *at = match self.store {
                        Store::Plain => a,
                        Store::Relu => a.max(0.0),
                        Store::Add => *at + a,
                    };
                }
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;
    use std::ops::Range;

    use super::{Job, Store};

    /// f32 lanes of a 256-bit and of a 512-bit vector.
    const L256: usize = 8;
    const L512: usize = 16;

    /// # Safety
    /// As [`super::linear`], on a CPU with AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn avx2(job: &Job<'_>, rows: Range<usize>) {
        /// Rows of a tile.
        const R: usize = 6;
        let mut r = rows.start;
        while r + R <= rows.end {
            band256::<R>(job, r);
            r += R;
        }
        while r < rows.end {
            band256::<1>(job, r);
            r += 1;
        }
    }

    /// Rows `r0..r0 + R`, 16 outputs (two vectors) at a time.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn band256<const R: usize>(job: &Job<'_>, r0: usize) {
        let (inputs, outputs) = (job.lin.inputs, job.lin.outputs);
        let (w, b) = (job.lin.weights.as_ptr(), job.lin.bias.as_ptr());
        let x = |r: usize| job.x.at.add((r0 + r) * job.x.stride);
        for o0 in (0..outputs).step_by(2 * L256) {
            let bias = [
                _mm256_loadu_ps(b.add(o0)),
                _mm256_loadu_ps(b.add(o0 + L256)),
            ];
            let mut acc = [bias; R];
            for k in 0..inputs {
                let wk = w.add(k * outputs + o0);
                let (w0, w1) = (_mm256_loadu_ps(wk), _mm256_loadu_ps(wk.add(L256)));
                for (r, a) in acc.iter_mut().enumerate() {
                    let xv = _mm256_broadcast_ss(&*x(r).add(k));
                    a[0] = _mm256_fmadd_ps(xv, w0, a[0]);
                    a[1] = _mm256_fmadd_ps(xv, w1, a[1]);
                }
            }
            let zero = _mm256_setzero_ps();
            for (r, a) in acc.iter().enumerate() {
                let out = job.y.at.add((r0 + r) * job.y.stride + o0);
                for (v, &value) in a.iter().enumerate() {
                    let at = out.add(v * L256);
                    let value = match job.store {
                        Store::Plain => value,
                        Store::Relu => _mm256_max_ps(value, zero),
                        Store::Add => _mm256_add_ps(_mm256_loadu_ps(at), value),
                    };
                    _mm256_storeu_ps(at, value);
                }
            }
        }
    }

    /// # Safety
    /// As [`super::linear`], on a CPU with AVX-512F.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn avx512(job: &Job<'_>, rows: Range<usize>) {
        /// Rows of a tile.
        const R: usize = 8;
        let mut r = rows.start;
        while r + R <= rows.end {
            band512::<R>(job, r);
            r += R;
        }
        while r < rows.end {
            band512::<1>(job, r);
            r += 1;
        }
    }

    /// Rows `r0..r0 + R`, 32 outputs (two vectors) at a time.
    #[inline]
    #[target_feature(enable = "avx512f")]
    unsafe fn band512<const R: usize>(job: &Job<'_>, r0: usize) {
        let (inputs, outputs) = (job.lin.inputs, job.lin.outputs);
        let (w, b) = (job.lin.weights.as_ptr(), job.lin.bias.as_ptr());
        let x = |r: usize| job.x.at.add((r0 + r) * job.x.stride);
        for o0 in (0..outputs).step_by(2 * L512) {
            let bias = [
                _mm512_loadu_ps(b.add(o0)),
                _mm512_loadu_ps(b.add(o0 + L512)),
            ];
            let mut acc = [bias; R];
            for k in 0..inputs {
                let wk = w.add(k * outputs + o0);
                let (w0, w1) = (_mm512_loadu_ps(wk), _mm512_loadu_ps(wk.add(L512)));
                for (r, a) in acc.iter_mut().enumerate() {
                    let xv = _mm512_set1_ps(*x(r).add(k));
                    a[0] = _mm512_fmadd_ps(xv, w0, a[0]);
                    a[1] = _mm512_fmadd_ps(xv, w1, a[1]);
                }
            }
            let zero = _mm512_setzero_ps();
            for (r, a) in acc.iter().enumerate() {
                let out = job.y.at.add((r0 + r) * job.y.stride + o0);
                for (v, &value) in a.iter().enumerate() {
                    let at = out.add(v * L512);
                    let value = match job.store {
                        Store::Plain => value,
                        Store::Relu => _mm512_max_ps(value, zero),
                        Store::Add => _mm512_add_ps(_mm512_loadu_ps(at), value),
                    };
                    _mm512_storeu_ps(at, value);
                }
            }
        }
    }
}

#[cfg(target_arch = "aarch64")]
mod arm {
    use std::arch::aarch64::*;
    use std::ops::Range;

    use super::{Job, Store};

    /// f32 lanes of a NEON vector.
    const L: usize = 4;
    /// Vectors of outputs per tile.
    const V: usize = 4;

    /// # Safety
    /// As [`super::linear`] (NEON is part of aarch64).
    pub(super) unsafe fn neon(job: &Job<'_>, rows: Range<usize>) {
        /// Rows of a tile.
        const R: usize = 6;
        let mut r = rows.start;
        while r + R <= rows.end {
            band::<R>(job, r);
            r += R;
        }
        while r < rows.end {
            band::<1>(job, r);
            r += 1;
        }
    }

    /// Rows `r0..r0 + R`, 16 outputs (four vectors) at a time.
    #[inline]
    unsafe fn band<const R: usize>(job: &Job<'_>, r0: usize) {
        let (inputs, outputs) = (job.lin.inputs, job.lin.outputs);
        let (w, b) = (job.lin.weights.as_ptr(), job.lin.bias.as_ptr());
        let x = |r: usize| job.x.at.add((r0 + r) * job.x.stride);
        for o0 in (0..outputs).step_by(V * L) {
            let bias: [float32x4_t; V] = std::array::from_fn(|v| vld1q_f32(b.add(o0 + v * L)));
            let mut acc = [bias; R];
            for k in 0..inputs {
                let wk = w.add(k * outputs + o0);
                let wv: [float32x4_t; V] = std::array::from_fn(|v| vld1q_f32(wk.add(v * L)));
                for (r, a) in acc.iter_mut().enumerate() {
                    let xv = vdupq_n_f32(*x(r).add(k));
                    for (av, &wv) in a.iter_mut().zip(&wv) {
                        *av = vfmaq_f32(*av, xv, wv);
                    }
                }
            }
            let zero = vdupq_n_f32(0.0);
            for (r, a) in acc.iter().enumerate() {
                let out = job.y.at.add((r0 + r) * job.y.stride + o0);
                for (v, &value) in a.iter().enumerate() {
                    let at = out.add(v * L);
                    let value = match job.store {
                        Store::Plain => value,
                        Store::Relu => vmaxq_f32(value, zero),
                        Store::Add => vaddq_f32(vld1q_f32(at), value),
                    };
                    vst1q_f32(at, value);
                }
            }
        }
    }
}
