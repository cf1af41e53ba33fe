//! The native stem: the network's input normalisation and its first two
//! stages (MODEL.md §2: conv1a, conv1b, pool, conv2a, conv2b, pool) run by
//! our own SIMD kernels, and tract runs the graph from the second pool on.
//!
//! These four convolutions have only 24 output channels, at full and half
//! resolution: the matrix-product form tract gives them keeps its wide row
//! tiles mostly empty, and they took about a third of the network's time
//! (BENCHMARKS.md, "Native stem"). Here a tile holds two rows by six
//! channels by 8-32 columns in registers over every input channel and tap,
//! the ReLU and the pooling are applied in the same pass, and no padding
//! pass is needed: the maps keep a zero border.
//!
//! It is used when the graph starts with exactly that chain
//! ([`graph::find`]) and the CPU has a kernel (AVX-512F or AVX2 + FMA on
//! x86-64, NEON on aarch64); otherwise tract runs the whole graph.
//! Results equal tract's up to the order of the sums.
#![allow(unsafe_code)]

mod file;
mod graph;
mod layout;
mod scalar;

#[cfg(target_arch = "aarch64")]
mod neon;
#[cfg(target_arch = "x86_64")]
mod x86;

#[cfg(test)]
mod tests;

use std::ops::Range;
use std::sync::Arc;

use liftfeat_core::view::GridSize;

pub(crate) use file::{from_bytes, to_bytes};
pub(crate) use graph::{cut, find, StemWeights};
use layout::{Layout, Pass, CHANNELS, PAIR};

/// Resolution divisor at the stem's output (two 2x2 poolings).
pub(crate) const OUTPUT_SCALE: usize = 4;

/// The SIMD kernel family this CPU runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Isa {
    /// x86-64 with AVX-512F.
    #[cfg(target_arch = "x86_64")]
    Avx512,
    /// x86-64 with AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// aarch64 (NEON is part of the base ISA).
    #[cfg(target_arch = "aarch64")]
    Neon,
    /// Plain Rust, slower than tract: only for compiled models, whose graph
    /// starts after the stem.
    Scalar,
}

impl Isa {
    /// The best kernel family of this CPU, `None` where there is none.
    pub fn detect() -> Option<Self> {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return Some(Self::Avx512);
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return Some(Self::Avx2);
            }
        }
        #[cfg(target_arch = "aarch64")]
        {
            return Some(Self::Neon);
        }
        #[allow(unreachable_code)]
        None
    }

    /// Columns one tile covers; every map width must be a multiple of it.
    fn width_multiple(self) -> usize {
        match self {
            #[cfg(target_arch = "x86_64")]
            Self::Avx512 => 16,
            #[cfg(target_arch = "x86_64")]
            Self::Avx2 => 8,
            #[cfg(target_arch = "aarch64")]
            Self::Neon => 8,
            Self::Scalar => 1,
        }
    }

    /// Runs the kernel of this family.
    ///
    /// # Safety
    /// As [`scalar::conv`], on raw pointers: `pass.src` holds `pass.sl`
    /// with its zero border, `pass.dst` holds `pass.dl`, the input width
    /// suits the family ([`Isa::width_multiple`]), and no other thread
    /// writes the rows of `pass.dst` that `pairs` covers.
    unsafe fn conv(self, pass: &Pass<'_>, pairs: Range<usize>) {
        match self {
            #[cfg(target_arch = "x86_64")]
            Self::Avx512 => x86::conv_avx512(pass, pairs),
            #[cfg(target_arch = "x86_64")]
            Self::Avx2 => x86::conv_avx2(pass, pairs),
            #[cfg(target_arch = "aarch64")]
            Self::Neon => neon::conv_neon(pass, pairs),
            Self::Scalar => {
                let src = std::slice::from_raw_parts(pass.src, pass.sl.len());
                let dst = pass.dst;
                let write = |at: usize, v: f32| *dst.add(at) = v;
                scalar::conv(src, pass.sl, pass.conv, pass.dl, pairs, pass.pool, write);
            }
        }
    }
}

/// The stem with its buffers, for one input size.
#[derive(Debug)]
pub(crate) struct Stem {
    weights: Arc<StemWeights>,
    isa: Isa,
    threads: usize,
    input: GridSize,
    /// Normalised image, one channel, with border.
    normed: Vec<f32>,
    /// conv1a output, full resolution, with border.
    full: Vec<f32>,
    /// Pooled conv1b output, half resolution, with border.
    half: Vec<f32>,
    /// conv2a output, half resolution, with border.
    half2: Vec<f32>,
}

impl Stem {
    /// A stem for `input` on `threads`; `None` if this CPU has no SIMD
    /// kernel or the input size does not suit it.
    pub fn new(weights: Arc<StemWeights>, input: GridSize, threads: usize) -> Option<Self> {
        let isa = Isa::detect()?;
        Self::with_isa(weights, input, threads, isa)
    }

    /// As [`Stem::new`], with the plain-Rust kernel where this CPU has no
    /// SIMD one; `None` only if the input size does not suit the stem.
    pub fn new_or_scalar(
        weights: Arc<StemWeights>,
        input: GridSize,
        threads: usize,
    ) -> Option<Self> {
        let isa = Isa::detect().unwrap_or(Isa::Scalar);
        Self::with_isa(weights.clone(), input, threads, isa)
            .or_else(|| Self::with_isa(weights, input, threads, Isa::Scalar))
    }

    fn with_isa(
        weights: Arc<StemWeights>,
        input: GridSize,
        threads: usize,
        isa: Isa,
    ) -> Option<Self> {
        let GridSize { height, width } = input;
        let even = height.is_multiple_of(OUTPUT_SCALE) && width.is_multiple_of(OUTPUT_SCALE);
        if !even || !(width / 2).is_multiple_of(isa.width_multiple()) {
            return None;
        }
        let [normed, full, half, half2] = layouts(input);
        Some(Self {
            weights,
            isa,
            threads: threads.max(1),
            input,
            normed: vec![0.0; normed.len()],
            full: vec![0.0; full.len()],
            half: vec![0.0; half.len()],
            half2: vec![0.0; half2.len()],
        })
    }

    /// A stem with the same weights and fresh buffers.
    pub fn fork(&self) -> Self {
        Self {
            weights: Arc::clone(&self.weights),
            isa: self.isa,
            threads: self.threads,
            input: self.input,
            normed: vec![0.0; self.normed.len()],
            full: vec![0.0; self.full.len()],
            half: vec![0.0; self.half.len()],
            half2: vec![0.0; self.half2.len()],
        }
    }

    /// Shape of the stem's output tensor (`1 x 24 x H/4 x W/4`).
    pub fn output_shape(&self) -> [usize; 4] {
        output_shape(self.input)
    }

    /// Runs the stem on a `H x W` network input into `out`, a dense
    /// [`Stem::output_shape`] map.
    pub fn run(&mut self, image: &[f32], out: &mut [f32]) {
        let [nl, fl, hl, _] = layouts(self.input);
        let ol = output_layout(self.input);
        debug_assert_eq!(image.len(), self.input.height * self.input.width);
        debug_assert_eq!(out.len(), ol.len());
        self.weights.norm.apply(image, &mut self.normed, &nl);
        let [c1a, c1b, c2a, c2b] = &self.weights.layers;
        let full_pairs = self.input.height / PAIR;
        let half_pairs = full_pairs / 2;
        let passes = [
            (
                self.normed.as_ptr(),
                &nl,
                c1a,
                self.full.as_mut_ptr(),
                &fl,
                false,
                full_pairs,
            ),
            (
                self.full.as_ptr(),
                &fl,
                c1b,
                self.half.as_mut_ptr(),
                &hl,
                true,
                full_pairs,
            ),
            (
                self.half.as_ptr(),
                &hl,
                c2a,
                self.half2.as_mut_ptr(),
                &hl,
                false,
                half_pairs,
            ),
            (
                self.half2.as_ptr(),
                &hl,
                c2b,
                out.as_mut_ptr(),
                &ol,
                true,
                half_pairs,
            ),
        ];
        for (src, sl, conv, dst, dl, pool, pairs) in passes {
            let pass = Pass {
                src,
                sl,
                conv,
                dst,
                dl,
                pool,
            };
            self.run_layer(&pass, pairs);
        }
    }

    /// One layer over `pairs` row pairs, split in contiguous runs over the
    /// threads (the first on the calling thread).
    fn run_layer(&self, pass: &Pass<'_>, pairs: usize) {
        let isa = self.isa;
        let chunk = pairs.div_ceil(self.threads.min(pairs).max(1));
        // SAFETY: the buffers match their layouts (`layouts`), the widths
        // suit the kernel (`with_isa`), and each thread gets its own rows.
        let job = |range: Range<usize>| unsafe { isa.conv(pass, range) };
        std::thread::scope(|scope| {
            let mut start = chunk.min(pairs);
            while start < pairs {
                let end = (start + chunk).min(pairs);
                scope.spawn(move || job(start..end));
                start = end;
            }
            job(0..chunk.min(pairs));
        });
    }
}

/// Layouts of the normalised input, the conv1a map, and the two
/// half-resolution maps.
fn layouts(input: GridSize) -> [Layout; 4] {
    let GridSize { height, width } = input;
    let half = Layout::padded(CHANNELS, height / 2, width / 2);
    [
        Layout::padded(1, height, width),
        Layout::padded(CHANNELS, height, width),
        half,
        half,
    ]
}

fn output_layout(input: GridSize) -> Layout {
    Layout::dense(
        CHANNELS,
        input.height / OUTPUT_SCALE,
        input.width / OUTPUT_SCALE,
    )
}

/// Shape of the stem's output for `input`.
pub(crate) fn output_shape(input: GridSize) -> [usize; 4] {
    [
        1,
        CHANNELS,
        input.height / OUTPUT_SCALE,
        input.width / OUTPUT_SCALE,
    ]
}
