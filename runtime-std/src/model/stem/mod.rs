//! The native stem: the network's input normalisation and its first two
//! stages (MODEL.md §2: conv1a, conv1b, pool, conv2a, conv2b, pool) run by
//! our own SIMD kernels ([`super::conv3x3`]), and tract runs the graph from
//! the second pool on.
//!
//! These four convolutions have only 24 output channels, at full and half
//! resolution: the matrix-product form tract gives them keeps its wide row
//! tiles mostly empty, and they took about a third of the network's time
//! (BENCHMARKS.md, "Native stem"). Here a tile holds two rows by six
//! channels by 8-32 columns in registers over every input channel and tap,
//! the ReLU and the pooling are applied in the same pass, and no padding
//! pass is needed: the maps keep a zero border. The maps of conv1a and
//! conv2a are never held whole: each is made a band of rows at a time, just
//! before conv1b or conv2b reads it, so the band stays in cache.
//!
//! It is used when the graph starts with exactly that chain
//! ([`graph::find`]) and the CPU has a kernel (AVX-512F or AVX2 + FMA on
//! x86-64, NEON on aarch64); otherwise tract runs the whole graph.
//! Results equal tract's up to the order of the sums.
#![allow(unsafe_code)]

mod file;
mod graph;

#[cfg(test)]
mod tests;

use std::ops::Range;
use std::sync::Arc;

use liftfeat_core::view::GridSize;
use rayon::ThreadPool;

use super::conv3x3::{Activation, Isa, Layout, PackedConv, Pass, BORDER, PAIR};
pub(crate) use file::{from_bytes, to_bytes};
pub(crate) use graph::{cut, find, StemWeights};

/// Channels of every stem layer after the first (MODEL.md §2, stages 1-2).
pub(crate) const CHANNELS: usize = 24;
/// Resolution divisor at the stem's output (two 2x2 poolings).
pub(crate) const OUTPUT_SCALE: usize = 4;
/// Row pairs of a stage's output per band of its first convolution's map.
const BAND_PAIRS: usize = 4;
/// Rows of a band: two per pair and one more on each side.
const BAND_ROWS: usize = PAIR * BAND_PAIRS + 2;

/// The stem with its buffers, for one input size.
#[derive(Debug)]
pub(crate) struct Stem {
    weights: Arc<StemWeights>,
    isa: Isa,
    input: GridSize,
    /// Normalised image, one channel, with border.
    normed: Vec<f32>,
    /// One band per thread for conv1a, and one for conv2a: each stage
    /// has its own, whose zero border columns no other layout overwrites.
    bands: [Vec<Vec<f32>>; 2],
    /// Pooled conv1b output, half resolution, with border.
    half: Vec<f32>,
}

impl Stem {
    /// A stem for `input`; `None` if this CPU has no SIMD kernel or the
    /// input size does not suit it.
    pub fn new(weights: Arc<StemWeights>, input: GridSize) -> Option<Self> {
        let isa = Isa::detect()?;
        Self::with_isa(weights, input, isa)
    }

    /// As [`Stem::new`], with the plain-Rust kernel where this CPU has no
    /// SIMD one; `None` only if the input size does not suit the stem.
    pub fn new_or_scalar(weights: Arc<StemWeights>, input: GridSize) -> Option<Self> {
        let isa = Isa::detect().unwrap_or(Isa::Scalar);
        Self::with_isa(weights.clone(), input, isa)
            .or_else(|| Self::with_isa(weights, input, Isa::Scalar))
    }

    fn with_isa(weights: Arc<StemWeights>, input: GridSize, isa: Isa) -> Option<Self> {
        let GridSize { height, width } = input;
        let even = height.is_multiple_of(OUTPUT_SCALE) && width.is_multiple_of(OUTPUT_SCALE);
        if !even || !(width / 2).is_multiple_of(isa.width_multiple()) {
            return None;
        }
        let Layouts { normed, half, .. } = Layouts::new(input);
        Some(Self {
            weights,
            isa,
            input,
            normed: vec![0.0; normed.len()],
            bands: [Vec::new(), Vec::new()],
            half: vec![0.0; half.len()],
        })
    }

    /// A stem with the same weights and fresh buffers.
    pub fn fork(&self) -> Self {
        Self {
            weights: Arc::clone(&self.weights),
            isa: self.isa,
            input: self.input,
            normed: vec![0.0; self.normed.len()],
            bands: [Vec::new(), Vec::new()],
            half: vec![0.0; self.half.len()],
        }
    }

    /// Shape of the stem's output tensor (`1 x 24 x H/4 x W/4`).
    pub fn output_shape(&self) -> [usize; 4] {
        output_shape(self.input)
    }

    /// Runs the stem on a `H x W` network input into `out`, a dense
    /// [`Stem::output_shape`] map, on the workers of `pool` (none: on the
    /// calling thread).
    pub fn run(&mut self, image: &[f32], out: &mut [f32], pool: Option<&ThreadPool>) {
        let workers = pool.map_or(1, |p| p.current_num_threads().max(1));
        let widths = [self.input.width, self.input.width / 2];
        for (set, width) in self.bands.iter_mut().zip(widths) {
            // Zeroed once: the kernels never write a band's border columns.
            set.resize_with(workers, || vec![0.0; band_layout(width).len()]);
        }
        let l = Layouts::new(self.input);
        debug_assert_eq!(image.len(), self.input.height * self.input.width);
        debug_assert_eq!(out.len(), l.out.len());
        self.weights.norm.apply(image, &mut self.normed, &l.normed);
        let [c1a, c1b, c2a, c2b] = &self.weights.layers;
        let stage1 = Stage {
            isa: self.isa,
            first: c1a,
            second: c1b,
            src: self.normed.as_ptr(),
            sl: &l.normed,
            bl: &band_layout(self.input.width),
            dst: self.half.as_mut_ptr(),
            dl: &l.half,
        };
        stage1.run_on(&mut self.bands[0], pool);
        let stage2 = Stage {
            isa: self.isa,
            first: c2a,
            second: c2b,
            src: self.half.as_ptr(),
            sl: &l.half,
            bl: &band_layout(self.input.width / 2),
            dst: out.as_mut_ptr(),
            dl: &l.out,
        };
        stage2.run_on(&mut self.bands[1], pool);
    }
}

/// One stage: a 3x3 convolution with ReLU, then another with ReLU and the
/// 2x2 pool. The first one's map is made a band of rows at a time, just
/// before the second reads it.
struct Stage<'a> {
    isa: Isa,
    first: &'a PackedConv,
    second: &'a PackedConv,
    /// Stage input, laid out as `sl`, with its zero border.
    src: *const f32,
    sl: &'a Layout,
    /// Layout of a band.
    bl: &'a Layout,
    /// Stage output (pooled), laid out as `dl`.
    dst: *mut f32,
    dl: &'a Layout,
}

// SAFETY: the threads read `src` and write disjoint rows of `dst`; each
// has its own band.
unsafe impl Send for Stage<'_> {}
unsafe impl Sync for Stage<'_> {}

impl Stage<'_> {
    /// Row pairs of the stage's input.
    fn pairs(&self) -> usize {
        self.sl.height / PAIR
    }

    /// The whole stage, its row pairs split in contiguous runs over the
    /// workers of `pool` (or on the calling thread), one band each.
    fn run_on(&self, bands: &mut [Vec<f32>], pool: Option<&ThreadPool>) {
        let pairs = self.pairs();
        let Some(pool) = pool.filter(|_| bands.len() > 1) else {
            if let Some(band) = bands.first_mut() {
                self.run(band, 0..pairs);
            }
            return;
        };
        let chunk = pairs.div_ceil(bands.len().min(pairs).max(1));
        pool.scope(|scope| {
            for (t, band) in bands.iter_mut().enumerate() {
                let start = (t * chunk).min(pairs);
                let end = (start + chunk).min(pairs);
                if start < end {
                    scope.spawn(move |_| self.run(band, start..end));
                }
            }
        });
    }

    /// The second convolution + pool for the row pairs `range`, with `band`
    /// for the first one. A band's last three rows are the next band's
    /// first three (moved, not computed again).
    fn run(&self, band: &mut [f32], range: Range<usize>) {
        let pairs = self.pairs();
        let mut p0 = range.start;
        // First pair of the first convolution still to compute.
        let mut next = p0.saturating_sub(1);
        while p0 < range.end {
            let p1 = (p0 + BAND_PAIRS).min(range.end);
            // Band row 0 holds map row 2 p0 - 1, the row above the pairs.
            let bl = self.bl.with_first_row((PAIR * p0) as isize - 1);
            if p0 == 0 {
                zero_row(band, &bl, -1);
            }
            if p0 > range.start {
                carry_rows(band, self.bl);
            }
            let first = Pass {
                src: self.src,
                sl: self.sl,
                conv: self.first,
                dst: band.as_mut_ptr(),
                dl: &bl,
                act: Activation::RELU,
                pool: false,
            };
            let second = Pass {
                src: band.as_ptr(),
                sl: &bl,
                conv: self.second,
                dst: self.dst,
                dl: self.dl,
                act: Activation::RELU,
                pool: true,
            };
            let end = (p1 + 1).min(pairs);
            // SAFETY: the maps match their layouts; the first convolution's
            // rows up to 2 p1 + 2 fall in the band with its border rows,
            // and this thread alone writes the band and rows p0..p1 of the
            // output.
            unsafe { self.isa.conv(&first, next..end) };
            if p1 == pairs {
                zero_row(band, &bl, (PAIR * p1) as isize);
            }
            // SAFETY: as above.
            unsafe { self.isa.conv(&second, p0..p1) };
            next = end;
            p0 = p1;
        }
    }
}

/// Rows a band hands on to the next: the next band's rows 0, 1, 2 are this
/// band's last three.
const CARRIED_ROWS: usize = 3;

/// Moves the last [`CARRIED_ROWS`] rows of a full band (`layout`, its rows
/// `BAND_ROWS - 2 ..= BAND_ROWS`, the bottom border row included) to its
/// rows `0..3`, every channel.
fn carry_rows(band: &mut [f32], layout: &Layout) {
    let from = (BAND_ROWS + 1 - CARRIED_ROWS) as isize;
    let len = CARRIED_ROWS * layout.stride;
    for c in 0..layout.channels {
        let src = layout.index(c, from, -(BORDER as isize));
        let dst = layout.index(c, 0, -(BORDER as isize));
        band.copy_within(src..src + len, dst);
    }
}

/// Zeroes row `y` of every channel of a band (the map's top or bottom
/// padding).
fn zero_row(band: &mut [f32], layout: &Layout, y: isize) {
    for c in 0..layout.channels {
        let at = layout.index(c, y, 0);
        band[at..at + layout.width].fill(0.0);
    }
}

/// Layout of a band of a map `width` wide.
fn band_layout(width: usize) -> Layout {
    Layout::padded(CHANNELS, BAND_ROWS, width)
}

/// The maps the stem keeps whole.
struct Layouts {
    /// The normalised input.
    normed: Layout,
    /// Stage 1's output, stage 2's input.
    half: Layout,
    /// The stem's output (dense, as tract takes it).
    out: Layout,
}

impl Layouts {
    fn new(input: GridSize) -> Self {
        let GridSize { height, width } = input;
        Self {
            normed: Layout::padded(1, height, width),
            half: Layout::padded(CHANNELS, height / 2, width / 2),
            out: Layout::dense(CHANNELS, height / OUTPUT_SCALE, width / OUTPUT_SCALE),
        }
    }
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
