//! The native keypoint and descriptor heads (MODEL.md §3): two chains of
//! 3x3 convolutions on the fused 1/8 feature map, run by our own kernels
//! ([`super::conv3x3`]) beside the native normal head. tract then runs
//! only the lifting, from the raw descriptors and the normals.
//!
//! The keypoint head's six convolutions (64 to 128 channels, then the 65
//! logits) and the descriptor head's four are the larger part of what
//! tract ran after the stem and the normal head: matrix products of a
//! few thousand columns, each with its own im2col and packing pass. Here
//! every layer reads the last one's map straight from a buffer with a
//! zero border, so no padding or packing pass is needed, and each layer's
//! row pairs are split over the workers.
//!
//! Used when the graph has both heads as plain chains of convolutions and
//! ReLUs (found by `crate::model::graph_match::conv_heads`), the normal
//! head is native too, and this CPU has a SIMD kernel; otherwise tract
//! runs them. A map width no kernel tiles is computed a few columns wider. Results equal tract's up to the order
//! of the sums.
#![allow(unsafe_code)]

mod weights;

#[cfg(test)]
pub(crate) mod tests;

use std::sync::Arc;

use liftfeat_core::view::GridSize;
use liftfeat_core::CELL;
use rayon::ThreadPool;

use super::conv3x3::{copy_in, copy_out, split_rows, zero_extra_columns, Isa, Layout, Pass, PAIR};
pub(crate) use weights::{Chain, HeadsWeights, Layer};

/// The two heads with their buffers, for one input size.
#[derive(Debug)]
pub(crate) struct ConvHeads {
    weights: Arc<HeadsWeights>,
    /// Rows and columns of the 1/8 map.
    grid: GridSize,
    /// Columns the kernels compute: the map's, or more to fill a tile.
    columns: usize,
    isa: Isa,
    /// The feature map, with a zero border.
    features: Vec<f32>,
    /// Two maps between layers, with a zero border, as wide as the widest.
    inner: [Vec<f32>; 2],
}

impl ConvHeads {
    /// Heads for network input `input`; `None` if this CPU has no SIMD
    /// kernel, or the 1/8 map has an odd row count.
    pub fn new(weights: Arc<HeadsWeights>, input: GridSize) -> Option<Self> {
        Self::with_isa(weights, input, Isa::detect()?)
    }

    fn with_isa(weights: Arc<HeadsWeights>, input: GridSize, isa: Isa) -> Option<Self> {
        let grid = GridSize::new(input.height / CELL, input.width / CELL);
        let exact = grid.height * CELL == input.height && grid.width * CELL == input.width;
        if !exact || grid.height == 0 || grid.width == 0 || !grid.height.is_multiple_of(PAIR) {
            return None;
        }
        let (isa, columns) = isa.tiling(grid.width)?;
        let plane = Layout::padded(1, grid.height, columns).plane;
        let widest = [&weights.keypoints, &weights.descriptors]
            .iter()
            .flat_map(|c| c.layers.iter().map(|l| l.conv.outputs))
            .max()
            .unwrap_or(0);
        Some(Self {
            features: vec![0.0; weights.input_channels() * plane],
            inner: [vec![0.0; widest * plane], vec![0.0; widest * plane]],
            weights,
            grid,
            columns,
            isa,
        })
    }

    /// Heads with the same weights and fresh buffers.
    pub fn fork(&self) -> Self {
        Self {
            weights: Arc::clone(&self.weights),
            grid: self.grid,
            columns: self.columns,
            isa: self.isa,
            features: vec![0.0; self.features.len()],
            inner: self.inner.each_ref().map(|b| vec![0.0; b.len()]),
        }
    }

    /// Shape of the keypoint head's output (the logits).
    pub fn logits_shape(&self) -> [usize; 4] {
        self.shape(self.weights.keypoints.outputs())
    }

    /// Shape of the descriptor head's output (the raw descriptors).
    pub fn descriptors_shape(&self) -> [usize; 4] {
        self.shape(self.weights.descriptors.outputs())
    }

    fn shape(&self, channels: usize) -> [usize; 4] {
        [1, channels, self.grid.height, self.grid.width]
    }

    /// A padded map of `channels` as the kernels compute it.
    fn layout(&self, channels: usize) -> Layout {
        Layout::padded(channels, self.grid.height, self.columns)
    }

    /// Runs both heads on `features` (dense, `1 x C x H/8 x W/8`) into
    /// `logits` and `descriptors` (dense, of their shapes), on the workers
    /// of `pool` (none: on the calling thread).
    pub fn run(
        &mut self,
        features: &[f32],
        logits: &mut [f32],
        descriptors: &mut [f32],
        pool: Option<&ThreadPool>,
    ) {
        let GridSize { height, width } = self.grid;
        let channels = self.weights.input_channels();
        debug_assert_eq!(features.len(), channels * height * width);
        let padded = self.layout(channels);
        // Only the map's own columns are ever written, so the border and
        // any extra columns stay zero.
        copy_in(features, &padded, width, &mut self.features);
        let weights = Arc::clone(&self.weights);
        self.chain(&weights.keypoints, logits, pool);
        self.chain(&weights.descriptors, descriptors, pool);
    }

    /// One head from the padded feature map into `out` (dense).
    fn chain(&mut self, chain: &Chain, out: &mut [f32], pool: Option<&ThreadPool>) {
        let GridSize { height, width } = self.grid;
        debug_assert_eq!(out.len(), chain.outputs() * height * width);
        let pairs = height / PAIR;
        let last = chain.layers.len() - 1;
        let direct = self.columns == width;
        let mut src = self.features.as_ptr();
        for (i, layer) in chain.layers.iter().enumerate() {
            let sl = self.layout(layer.conv.inputs);
            let inner = &mut self.inner[i % 2];
            let (dst, dl) = if i == last && direct {
                let dense = Layout::dense(layer.conv.outputs, height, width);
                (out.as_mut_ptr(), dense)
            } else {
                let padded = Layout::padded(layer.conv.outputs, height, self.columns);
                (inner.as_mut_ptr(), padded)
            };
            let pass = Pass {
                src,
                sl: &sl,
                conv: &layer.conv,
                dst,
                dl: &dl,
                act: layer.act,
                pool: false,
            };
            let isa = self.isa;
            split_rows(pairs, pool, |range| {
                // SAFETY: `src` holds `sl` with its zero border (the
                // feature map or the last layer's output), `dst` holds
                // `dl` (the inner buffers hold the most channels of any
                // layer), the width suits `isa` (`with_isa`), `src` and
                // `dst` are different buffers, and each worker writes its
                // own pairs.
                unsafe { isa.conv(&pass, range) };
            });
            let map = &mut self.inner[i % 2];
            if i < last {
                zero_extra_columns(map, &dl, 0..dl.channels, width);
            } else if !direct {
                copy_out(map, &dl, width, out);
            }
            src = self.inner[i % 2].as_ptr();
        }
    }
}
