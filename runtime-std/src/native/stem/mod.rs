//! The native stem: the network's input normalisation and its first three
//! stages (MODEL.md §2: conv1a, conv1b, pool, conv2a, conv2b, pool, conv3a,
//! conv3b, pool) run by our own SIMD kernels ([`super::conv3x3`]), and
//! tract runs the graph from the third pool on. The third stage is taken
//! where it matches; the first two are required.
//!
//! The first four convolutions have only 24 output channels, at full and
//! half resolution: the matrix-product form tract gives them keeps its wide
//! row tiles mostly empty, and they took about a third of the network's
//! time in tract (BENCHMARKS.md, `--tract-only`). Here a tile holds two
//! rows by six channels by 8-32 columns in registers over every input
//! channel and tap, the ReLU and the pooling are applied in the same pass,
//! and no padding pass is needed: the maps keep a zero border. The maps of each stage's
//! first convolution are never held whole: each is made a band of rows at
//! a time, just before the second one reads it, so the band stays in cache.
//!
//! It is used when the graph starts with exactly that chain (found by
//! `crate::model::graph_match::stem`) and the CPU has a kernel (AVX-512F or AVX2 + FMA on
//! x86-64, NEON on aarch64); otherwise tract runs the whole graph.
//! Results equal tract's up to the order of the sums.
#![allow(unsafe_code)]

mod file;
mod weights;

#[cfg(test)]
mod tests;

use std::ops::Range;
use std::sync::Arc;

use liftfeat_core::view::GridSize;
use rayon::ThreadPool;

use super::conv3x3::{Activation, Isa, Layout, PackedConv, Pass, BORDER, PAIR};
pub(crate) use file::{from_bytes, to_bytes};
pub(crate) use weights::{InstanceNorm, StemWeights, REQUIRED_STAGES, STAGES, STAGE_CONVS};

/// Row pairs of a stage's output per band of its first convolution's map.
const BAND_PAIRS: usize = 4;
/// Rows of a band: two per pair and one more on each side.
const BAND_ROWS: usize = PAIR * BAND_PAIRS + 2;

/// The stem with its buffers, for one input size.
#[derive(Debug)]
pub(crate) struct Stem {
    weights: Arc<StemWeights>,
    /// Kernel family of each stage, for its input width.
    isas: Vec<Isa>,
    input: GridSize,
    /// Normalised image, one channel, with border.
    normed: Vec<f32>,
    /// Per stage, one band per thread for its first convolution: each
    /// stage has its own, whose zero border columns no other layout
    /// overwrites.
    bands: Vec<Vec<Vec<f32>>>,
    /// Pooled outputs of every stage but the last, with border.
    maps: Vec<Vec<f32>>,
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
        let scale = 1 << weights.stages();
        if !height.is_multiple_of(scale) || !width.is_multiple_of(scale) {
            return None;
        }
        // Stage s reads a map `width >> s` wide.
        let isas = (0..weights.stages())
            .map(|s| isa.for_width(width >> s))
            .collect::<Option<Vec<Isa>>>()?;
        let l = Layouts::new(&weights, input);
        Some(Self {
            isas,
            input,
            normed: vec![0.0; l.normed.len()],
            bands: vec![Vec::new(); weights.stages()],
            maps: l.maps.iter().map(|m| vec![0.0; m.len()]).collect(),
            weights,
        })
    }

    /// A stem with the same weights and fresh buffers.
    pub fn fork(&self) -> Self {
        Self {
            weights: Arc::clone(&self.weights),
            isas: self.isas.clone(),
            input: self.input,
            normed: vec![0.0; self.normed.len()],
            bands: vec![Vec::new(); self.bands.len()],
            maps: self.maps.iter().map(|m| vec![0.0; m.len()]).collect(),
        }
    }

    /// Shape of the stem's output tensor (`1 x C x H/4 x W/4` for two
    /// stages, `H/8 x W/8` for three).
    pub fn output_shape(&self) -> [usize; 4] {
        self.weights.output_shape(self.input)
    }

    /// Runs the stem on a `H x W` network input into `out`, a dense
    /// [`Stem::output_shape`] map, on the workers of `pool` (none: on the
    /// calling thread).
    pub fn run(&mut self, image: &[f32], out: &mut [f32], pool: Option<&ThreadPool>) {
        let workers = pool.map_or(1, |p| p.current_num_threads().max(1));
        let l = Layouts::new(&self.weights, self.input);
        for (set, band) in self.bands.iter_mut().zip(&l.bands) {
            // Zeroed once: the kernels never write a band's border columns.
            set.resize_with(workers, || vec![0.0; band.len()]);
        }
        debug_assert_eq!(image.len(), self.input.height * self.input.width);
        debug_assert_eq!(out.len(), l.out.len());
        self.weights.norm.apply(image, &mut self.normed, &l.normed);
        let stages = self.weights.stages();
        for s in 0..stages {
            let (src, sl) = match s {
                0 => (self.normed.as_ptr(), &l.normed),
                _ => (self.maps[s - 1].as_ptr(), &l.maps[s - 1]),
            };
            let (dst, dl) = match self.maps.get_mut(s) {
                Some(map) => (map.as_mut_ptr(), &l.maps[s]),
                None => (out.as_mut_ptr(), &l.out),
            };
            let stage = Stage {
                isa: self.isas[s],
                first: &self.weights.layers[STAGE_CONVS * s],
                second: &self.weights.layers[STAGE_CONVS * s + 1],
                src,
                sl,
                bl: &l.bands[s],
                dst,
                dl,
            };
            stage.run_on(&mut self.bands[s], pool);
        }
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

/// The maps of a stem, for one input size.
struct Layouts {
    /// The normalised input.
    normed: Layout,
    /// The pooled output of each stage but the last (the next one's input).
    maps: Vec<Layout>,
    /// The band of each stage's first convolution.
    bands: Vec<Layout>,
    /// The stem's output (dense, as tract takes it).
    out: Layout,
}

impl Layouts {
    fn new(weights: &StemWeights, input: GridSize) -> Self {
        let GridSize { height, width } = input;
        let stages = weights.stages();
        let channels = |s: usize| weights.layers[STAGE_CONVS * s].outputs;
        let [_, c, oh, ow] = weights.output_shape(input);
        Self {
            normed: Layout::padded(1, height, width),
            maps: (0..stages.saturating_sub(1))
                .map(|s| Layout::padded(channels(s), height >> (s + 1), width >> (s + 1)))
                .collect(),
            bands: (0..stages)
                .map(|s| Layout::padded(channels(s), BAND_ROWS, width >> s))
                .collect(),
            out: Layout::dense(c, oh, ow),
        }
    }
}
