//! What the native normal head computes with: its six packed convolutions,
//! the LeakyReLU and the normalisation's epsilon (found in a graph by
//! `crate::model::graph_match::normal_head`, stored by [`super::file`]),
//! and the shapes of its input and output.

use liftfeat_core::view::GridSize;
use liftfeat_core::{CELL, NORMAL_CHANNELS};

use crate::native::conv3x3::{Activation, PackedConv};

/// Convolutions of the head, batch norms folded in.
pub(crate) const LAYERS: usize = 6;

/// Everything the head computes with.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct HeadWeights {
    /// upsampleDa, convDepa, upsampleDb, convDepb, upsampleDc, convDepc
    /// (MODEL.md §3), each followed by the LeakyReLU.
    pub layers: [PackedConv; LAYERS],
    /// The LeakyReLU.
    pub act: Activation,
    /// Smallest norm the normals are divided by.
    pub epsilon: f32,
}

impl HeadWeights {
    /// Channels of the head's input (the fused 1/8 feature map).
    pub fn input_channels(&self) -> usize {
        self.layers[0].inputs
    }
}

/// Shape of the head's input for a network input of `input`.
pub(crate) fn input_shape(channels: usize, input: GridSize) -> [usize; 4] {
    [1, channels, input.height / CELL, input.width / CELL]
}

/// Shape of the normals for `input`.
pub(crate) fn output_shape(input: GridSize) -> [usize; 4] {
    [1, NORMAL_CHANNELS, input.height, input.width]
}
