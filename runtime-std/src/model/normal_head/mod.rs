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
//! network's time in tract once the stem was native (BENCHMARKS.md,
//! "Native normal head"). Here each step upsamples into the first channels
//! of a map with a zero border, the step's upsample convolution writes the
//! next channels of the same map (so the concatenation costs nothing), and
//! the step's convolution reads the whole map.
//!
//! Used when the graph has the exported head ([`graph::find`]) and every
//! map width suits a SIMD kernel of this CPU; otherwise tract runs it.
//! Results equal tract's up to the order of the sums.
#![allow(unsafe_code)]

mod file;
mod graph;
mod upsample;

#[cfg(test)]
mod tests;

use std::sync::Arc;

use liftfeat_core::view::GridSize;
use liftfeat_core::{CELL, NORMAL_CHANNELS};
use rayon::ThreadPool;

use super::conv3x3::{split_rows, Isa, Layout, PackedConv, Pass, BORDER, PAIR};
pub(crate) use file::{from_bytes, to_bytes};
pub(crate) use graph::{find, input_shape, output_shape, split, HeadWeights};
use upsample::upsample;

/// Decoder steps: 1/8 -> 1/4 -> 1/2 -> full resolution.
const STEPS: usize = 3;

/// One decoder step's maps.
#[derive(Debug)]
struct StepMaps {
    /// The upsampled input and, after it, the upsample convolution's
    /// output, with a zero border: the step convolution's input.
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
    /// The `cat` map of the step running: one buffer for all three, as
    /// long as the largest (each is dead once its step is done).
    cat: Vec<f32>,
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
                cat: Layout::padded(conv.inputs, h, w),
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
            cat: vec![0.0; cat_len(&steps)],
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
            cat: vec![0.0; self.cat.len()],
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
        let mut src: &[f32] = features;
        for (s, maps) in self.steps.iter().enumerate() {
            let [up, conv] = [&self.weights.layers[2 * s], &self.weights.layers[2 * s + 1]];
            let cat = &mut self.cat[..maps.cat.len()];
            // The last step's values lie where this layout keeps its border.
            zero_border(cat, &maps.cat);
            let step = Step {
                maps,
                up,
                conv,
                weights: &self.weights,
                cat: cat.as_mut_ptr(),
                dst: dsts[s],
            };
            step.run(src, &src_layout, pool);
            src_layout = maps.out;
            // SAFETY: the step wrote its whole output, `maps.out` long; the
            // next step only reads it.
            src = unsafe { std::slice::from_raw_parts(dsts[s], maps.out.len()) };
        }
        normalise(normals, self.weights.epsilon, pool);
    }
}

/// Floats of the largest `cat` map.
fn cat_len(steps: &[StepMaps]) -> usize {
    steps.iter().map(|s| s.cat.len()).max().unwrap_or(0)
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
    /// The `cat` map's buffer.
    cat: *mut f32,
    /// The step's output buffer.
    dst: *mut f32,
}

// SAFETY: the threads of each phase write disjoint channels or rows of
// `cat` and `dst`, and the buffers outlive the scoped threads.
unsafe impl Sync for Step<'_> {}

impl Step<'_> {
    /// Upsample, upsample convolution, step convolution: each a parallel
    /// phase, finished before the next starts.
    fn run(&self, src: &[f32], sl: &Layout, pool: Option<&ThreadPool>) {
        let StepMaps { cat, out, isa } = self.maps;
        split_rows(sl.channels, pool, |channels| {
            // SAFETY: `cat` holds its layout, which is twice `sl`'s size;
            // this thread alone writes these channels.
            unsafe { upsample(src, sl, self.cat, cat, channels) };
        });
        // SAFETY: the up convolution's channels lie after its input's, inside
        // `cat`.
        let up_dst = unsafe { self.cat.add(self.up.inputs * cat.plane) };
        let act = self.weights.act;
        let passes = [
            Pass {
                src: self.cat,
                sl: cat,
                conv: self.up,
                dst: up_dst,
                dl: cat,
                act,
                pool: false,
            },
            Pass {
                src: self.cat,
                sl: cat,
                conv: self.conv,
                dst: self.dst,
                dl: out,
                act,
                pool: false,
            },
        ];
        for pass in &passes {
            let pass = Shared(pass);
            split_rows(cat.height / PAIR, pool, |pairs| {
                // SAFETY: the maps hold their layouts, the width suits
                // `isa` (`NormalHead::with_isa`), and this thread alone
                // writes these rows; the up convolution reads channels it
                // does not write.
                unsafe { isa.conv(pass.0, pairs) };
            });
        }
    }
}

/// A value the threads of one phase share, pointing at buffers they
/// touch disjoint parts of.
#[derive(Clone, Copy)]
struct Shared<T>(T);
// SAFETY: see `Step`, and `normalise`.
unsafe impl<T> Sync for Shared<T> {}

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
                let at = |c: usize| p.0.add(c * plane + i);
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
