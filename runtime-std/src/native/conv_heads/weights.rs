//! What the native keypoint and descriptor heads compute with: one chain
//! of packed 3x3 convolutions per head, each followed by its activation
//! (found in a graph by `crate::model::graph_match::conv_heads`).

use crate::native::conv3x3::{Activation, PackedConv};

/// One convolution of a head and the activation after it.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Layer {
    /// The convolution, batch norm folded in.
    pub conv: PackedConv,
    /// ReLU, or [`Activation::IDENTITY`] where the graph has none.
    pub act: Activation,
}

/// A head: convolutions applied in order, each reading the last one's
/// output (the first reads the fused 1/8 feature map).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Chain {
    /// The layers, input side first; never empty.
    pub layers: Vec<Layer>,
}

impl Chain {
    /// A chain of `layers` whose channel counts follow on from one another;
    /// `None` for an empty chain or one whose counts do not.
    pub fn new(layers: Vec<Layer>) -> Option<Self> {
        let follows = layers
            .windows(2)
            .all(|w| w[0].conv.outputs == w[1].conv.inputs);
        (!layers.is_empty() && follows).then_some(Self { layers })
    }

    /// Channels the chain reads.
    pub fn inputs(&self) -> usize {
        self.layers.first().map_or(0, |l| l.conv.inputs)
    }

    /// Channels the chain writes.
    pub fn outputs(&self) -> usize {
        self.layers.last().map_or(0, |l| l.conv.outputs)
    }
}

/// Both heads (MODEL.md §3): the keypoint head makes the logits, the
/// descriptor head the raw descriptors that the lifting reads.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct HeadsWeights {
    /// `keypoint_head`: to the 65 logit channels.
    pub keypoints: Chain,
    /// `descriptor_head`: to the raw descriptor channels.
    pub descriptors: Chain,
}

impl HeadsWeights {
    /// Both heads, if they read the same number of channels.
    pub fn new(keypoints: Chain, descriptors: Chain) -> Option<Self> {
        (keypoints.inputs() == descriptors.inputs()).then_some(Self {
            keypoints,
            descriptors,
        })
    }

    /// Channels of the feature map both heads read.
    pub fn input_channels(&self) -> usize {
        self.keypoints.inputs()
    }
}
