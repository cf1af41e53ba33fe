//! The native normal head: the network's `depth_head` (MODEL.md §3, three
//! x2 decoder steps from the 1/8 feature map to unit normals at full
//! resolution) run by our own kernels ([`super::conv3x3`]), between two
//! tract plans: one up to the head's input, one from it and the normals on
//! (the keypoint and descriptor heads and the lifting, which reads the
//! normals).
//!
//! Its six convolutions have 3-32 output channels over maps of up to full
//! resolution, which tract's matrix tiles run mostly empty; with its
//! upsampling, concatenations and paddings the head took about 45 % of the
//! network's time in tract once the stem was native (BENCHMARKS.md: the
//! network with the native stem only, and with the head as well). Here each step upsamples into the
//! first channels of a map with a zero border, the step's upsample
//! convolution writes the next channels of the same map (so the
//! concatenation costs nothing), and the step's convolution reads it; the
//! map is made a band of rows at a time on each worker, never whole.
//!
//! Used when the graph has the head in a known exported form (found by
//! `crate::model::graph_match::normal_head`) and every map width suits a SIMD kernel of this CPU;
//! otherwise tract runs it.
//! Results equal tract's up to the order of the sums.
#![allow(unsafe_code)]

mod file;
mod weights;

#[cfg(test)]
mod tests;

use std::sync::Arc;

use liftfeat_core::view::GridSize;
use liftfeat_core::{CELL, NORMAL_CHANNELS};
use rayon::ThreadPool;

use super::conv3x3::{split_rows, Isa, Layout, PackedConv, Pass, BORDER, PAIR};
use super::shared::Shared;
use super::upsample::upsample;
pub(crate) use file::{from_bytes, to_bytes};
pub(crate) use weights::{input_shape, output_shape, HeadWeights, LAYERS};

/// Decoder steps: 1/8 -> 1/4 -> 1/2 -> full resolution.
const STEPS: usize = 3;
/// Row pairs of a step's output per band.
const BAND_PAIRS: usize = 24;
/// Rows a band holds beyond its output rows on each side: the step
/// convolution reads one more, and the upsample convolution, which works
/// in row pairs, computes two more and reads three.
const HALO: usize = 4;
/// Rows of a band.
const BAND_ROWS: usize = PAIR * BAND_PAIRS + 2 * HALO;

/// One decoder step's maps.
#[derive(Debug)]
struct StepMaps {
    /// A band of the step convolution's input: the upsampled input and,
    /// after it, the upsample convolution's output, with a zero border.
    cat: Layout,
    /// The step's output (dense).
    out: Layout,
    /// Kernel family for this step's width.
    isa: Isa,
}

/// The normal head with its buffers, for one input size.
#[derive(Debug)]
pub(crate) struct NormalHead {
    weights: Arc<HeadWeights>,
    input: GridSize,
    steps: [StepMaps; STEPS],
    /// One band buffer per worker, as long as the largest step's band;
    /// each step re-zeroes its border.
    bands: Vec<Vec<f32>>,
    /// Outputs of the first two steps (the last writes the normals).
    outs: [Vec<f32>; STEPS - 1],
}

impl NormalHead {
    /// A head for network input `input`; `None` if this CPU has no SIMD
    /// kernel for one of its map widths.
    pub fn new(weights: Arc<HeadWeights>, input: GridSize) -> Option<Self> {
        Self::with_isa(weights, input, Isa::detect()?)
    }

    /// As [`NormalHead::new`], with the plain-Rust kernel where this CPU
    /// has no SIMD one for a map width; `None` only if the input size does
    /// not suit the head.
    pub fn new_or_scalar(weights: Arc<HeadWeights>, input: GridSize) -> Option<Self> {
        let simd = Isa::detect().and_then(|isa| Self::with_isa(weights.clone(), input, isa));
        simd.or_else(|| Self::with_isa(weights, input, Isa::Scalar))
    }

    fn with_isa(weights: Arc<HeadWeights>, input: GridSize, isa: Isa) -> Option<Self> {
        let [_, _, h8, w8] = input_shape(weights.input_channels(), input);
        if h8 == 0 || w8 == 0 || input.height != h8 * CELL || input.width != w8 * CELL {
            return None;
        }
        let mut steps = Vec::with_capacity(STEPS);
        let mut channels = weights.input_channels();
        for s in 0..STEPS {
            let [up, conv] = [&weights.layers[2 * s], &weights.layers[2 * s + 1]];
            let (h, w) = (h8 << (s + 1), w8 << (s + 1));
            let fits = up.inputs == channels && conv.inputs == channels + up.outputs;
            if !fits {
                return None;
            }
            steps.push(StepMaps {
                cat: Layout::padded(conv.inputs, BAND_ROWS, w),
                out: Layout::dense(conv.outputs, h, w),
                isa: isa.for_width(w)?,
            });
            channels = conv.outputs;
        }
        if channels != NORMAL_CHANNELS {
            return None;
        }
        let steps: [StepMaps; STEPS] = steps.try_into().ok()?;
        Some(Self {
            weights,
            input,
            bands: Vec::new(),
            outs: [vec![0.0; steps[0].out.len()], vec![0.0; steps[1].out.len()]],
            steps,
        })
    }

    /// A head with the same weights and fresh buffers.
    pub fn fork(&self) -> Self {
        Self {
            weights: Arc::clone(&self.weights),
            input: self.input,
            steps: self.steps.each_ref().map(|s| StepMaps { ..*s }),
            bands: Vec::new(),
            outs: self.outs.each_ref().map(|o| vec![0.0; o.len()]),
        }
    }

    /// Shape of the head's input tensor (`1 x C x H/8 x W/8`).
    pub fn input_shape(&self) -> [usize; 4] {
        input_shape(self.weights.input_channels(), self.input)
    }

    /// Runs the head on `features` (dense, [`NormalHead::input_shape`])
    /// into `normals` (dense `3 x H x W`), on the workers of `pool` (none:
    /// on the calling thread).
    pub fn run(&mut self, features: &[f32], normals: &mut [f32], pool: Option<&ThreadPool>) {
        let [_, c, h8, w8] = self.input_shape();
        debug_assert_eq!(features.len(), c * h8 * w8);
        debug_assert_eq!(
            normals.len(),
            NORMAL_CHANNELS * self.input.height * self.input.width
        );
        let mut src_layout = Layout::dense(c, h8, w8);
        let [out_a, out_b] = &mut self.outs;
        let dsts: [*mut f32; STEPS] =
            [out_a.as_mut_ptr(), out_b.as_mut_ptr(), normals.as_mut_ptr()];
        let workers = pool.map_or(1, |p| p.current_num_threads().max(1));
        let band_len = self.steps.iter().map(|s| s.cat.len()).max().unwrap_or(0);
        self.bands.resize_with(workers, || vec![0.0; band_len]);
        let mut src: &[f32] = features;
        for (s, maps) in self.steps.iter().enumerate() {
            let [up, conv] = [&self.weights.layers[2 * s], &self.weights.layers[2 * s + 1]];
            let step = Step {
                maps,
                up,
                conv,
                weights: &self.weights,
                dst: dsts[s],
            };
            step.run_on(src, &src_layout, &mut self.bands, pool);
            src_layout = maps.out;
            // SAFETY: the step wrote its whole output, `maps.out` long; the
            // next step only reads it.
            src = unsafe { std::slice::from_raw_parts(dsts[s], maps.out.len()) };
        }
        normalise(normals, self.weights.epsilon, pool);
    }
}

/// Zeroes the border of every channel of a padded map: its top and bottom
/// rows, and the column on each side of every row.
fn zero_border(map: &mut [f32], layout: &Layout) {
    let edge = BORDER as isize;
    let (h, w) = (layout.height as isize, layout.width as isize);
    let row = layout.width + 2 * BORDER;
    for c in 0..layout.channels {
        for y in (-edge..0).chain(h..h + edge) {
            let at = layout.index(c, y, -edge);
            map[at..at + row].fill(0.0);
        }
        for y in 0..h {
            let left = layout.index(c, y, -edge);
            map[left..left + BORDER].fill(0.0);
            let right = layout.index(c, y, w);
            map[right..right + BORDER].fill(0.0);
        }
    }
}

/// One decoder step over raw buffers.
struct Step<'a> {
    maps: &'a StepMaps,
    up: &'a PackedConv,
    conv: &'a PackedConv,
    weights: &'a HeadWeights,
    /// The step's output buffer.
    dst: *mut f32,
}

// SAFETY: the workers read `src` and write disjoint rows of `dst`, each
// with its own band; the buffers outlive the scoped threads.
unsafe impl Sync for Step<'_> {}

impl Step<'_> {
    /// The step's output row pairs split in contiguous runs over the
    /// workers of `pool` (or on the calling thread), one band each.
    fn run_on(&self, src: &[f32], sl: &Layout, bands: &mut [Vec<f32>], pool: Option<&ThreadPool>) {
        let pairs = self.maps.out.height / PAIR;
        let Some(pool) = pool.filter(|_| bands.len() > 1 && pairs > 1) else {
            if let Some(band) = bands.first_mut() {
                self.run(src, sl, band, 0..pairs);
            }
            return;
        };
        let chunk = pairs.div_ceil(bands.len().min(pairs));
        pool.scope(|scope| {
            for (t, band) in bands.iter_mut().enumerate() {
                let start = (t * chunk).min(pairs);
                let end = (start + chunk).min(pairs);
                if start < end {
                    scope.spawn(move |_| self.run(src, sl, band, start..end));
                }
            }
        });
    }

    /// Output row pairs `range`, a band of at most [`BAND_PAIRS`] at a
    /// time: upsample the rows the band needs, run the upsample convolution
    /// on them (two pairs more than the band's, for the halo), then the
    /// step convolution on the band's pairs.
    fn run(&self, src: &[f32], sl: &Layout, band: &mut [f32], range: std::ops::Range<usize>) {
        let StepMaps { cat, out, isa } = self.maps;
        let band = &mut band[..cat.len()];
        // Another step's values may lie where this layout keeps its border.
        zero_border(band, cat);
        let pairs = out.height / PAIR;
        let height = out.height as isize;
        let act = self.weights.act;
        let mut p0 = range.start;
        while p0 < range.end {
            let p1 = (p0 + BAND_PAIRS).min(range.end);
            let bl = cat.with_first_row((PAIR * p0) as isize - HALO as isize);
            // The map's padding rows, where the band holds them.
            for y in [-1, height] {
                let first = bl.row_shift;
                if (first..first + BAND_ROWS as isize).contains(&y) {
                    zero_row(band, &bl, y);
                }
            }
            let base = band.as_mut_ptr();
            // Source row p makes output pair p. The step convolution reads
            // rows 2 p0 - 1 .. 2 p1 + 1; the up convolution makes them from
            // rows 2 p0 - 2 .. 2 p1 + 2, source rows p0 - 1 .. p1 + 1. (Its
            // pairs p0 - 1 and p1 also make rows 2 p0 - 2 and 2 p1 + 1 from
            // rows the band holds but this band did not upsample: never read.)
            let rows = p0.saturating_sub(1)..(p1 + 1).min(pairs);
            // SAFETY: the band holds output rows 2 p0 - 4 .. 2 p1 + 4 of
            // every channel; this thread alone writes it.
            unsafe { upsample(src, sl, base, &bl, rows) };
            let up_pairs = p0.saturating_sub(1)..(p1 + 1).min(pairs);
            let up = Pass {
                src: base,
                sl: &bl,
                conv: self.up,
                // SAFETY: the up convolution's channels follow its input's
                // inside the band.
                dst: unsafe { base.add(self.up.inputs * bl.plane) },
                dl: &bl,
                act,
                pool: false,
            };
            let step = Pass {
                src: base,
                sl: &bl,
                conv: self.conv,
                dst: self.dst,
                dl: out,
                act,
                pool: false,
            };
            // SAFETY: the maps hold their layouts and these rows, the width
            // suits `isa` (`NormalHead::with_isa`), the up convolution reads
            // channels it does not write, and this thread alone writes the
            // band and output pairs p0..p1.
            unsafe {
                isa.conv(&up, up_pairs);
                isa.conv(&step, p0..p1);
            }
            p0 = p1;
        }
    }
}

/// Zeroes map row `y` of every channel of a band, border columns included.
fn zero_row(band: &mut [f32], layout: &Layout, y: isize) {
    let edge = BORDER as isize;
    for c in 0..layout.channels {
        let at = layout.index(c, y, -edge);
        band[at..at + layout.width + 2 * BORDER].fill(0.0);
    }
}

/// Pixels of the normal map per normalisation task.
const PIXELS_PER_TASK: usize = 4096;

/// Divides each pixel's normal by its length, at least `epsilon`
/// (`F.normalize`).
fn normalise(normals: &mut [f32], epsilon: f32, pool: Option<&ThreadPool>) {
    let plane = normals.len() / NORMAL_CHANNELS;
    let base = Shared(normals.as_mut_ptr());
    split_rows(plane.div_ceil(PIXELS_PER_TASK), pool, |tasks| {
        let start = tasks.start * PIXELS_PER_TASK;
        let end = (tasks.end * PIXELS_PER_TASK).min(plane);
        let p = &base;
        for i in start..end {
            // SAFETY: `i < plane`; this thread alone touches pixels
            // `start..end` of each channel.
            unsafe {
                let at = |c: usize| p.get().add(c * plane + i);
                let mut sum = 0.0;
                for c in 0..NORMAL_CHANNELS {
                    sum += *at(c) * *at(c);
                }
                let norm = sum.sqrt().max(epsilon);
                for c in 0..NORMAL_CHANNELS {
                    *at(c) /= norm;
                }
            }
        }
    });
}
