//! What the native fusion computes with: stages 4-5 and the fusion's
//! convolutions (found in a graph by `crate::model::graph_match::fusion`).

use crate::native::conv3x3::{Activation, PackedConv};

/// The convolutions, in graph order.
pub(crate) const CONVS: usize = 8;
/// Positions in [`FusionWeights::convs`].
pub(crate) const CONV4A: usize = 0;
pub(crate) const CONV4B: usize = 1;
pub(crate) const CONV5A: usize = 2;
pub(crate) const CONV5B: usize = 3;
pub(crate) const UP5: usize = 4;
pub(crate) const FUSION45: usize = 5;
pub(crate) const UP4: usize = 6;
pub(crate) const FUSION34: usize = 7;

/// Everything the fusion computes with (MODEL.md §2).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct FusionWeights {
    /// conv4a, conv4b (ReLU, then the pool), conv5a, conv5b (the same),
    /// upsample5's convolution (batch norm folded, LeakyReLU),
    /// conv_fusion45 (none), upsample4's convolution, conv_fusion34.
    pub convs: [PackedConv; CONVS],
    /// The upsampling layers' LeakyReLU.
    pub act: Activation,
}

impl FusionWeights {
    /// The weights, if their channel counts chain as the fusion needs.
    pub fn new(convs: [PackedConv; CONVS], act: Activation) -> Option<Self> {
        let c = |i: usize| (convs[i].inputs, convs[i].outputs);
        let (x3, a4) = c(CONV4A);
        let (_, x4) = c(CONV4B);
        let (_, x5) = c(CONV5B);
        let ok = c(CONV4B).0 == a4
            && c(CONV5A).0 == x4
            && c(CONV5B).0 == c(CONV5A).1
            && c(UP5).0 == x5
            && c(FUSION45).0 == x4 + c(UP5).1
            && c(UP4).0 == c(FUSION45).1
            && c(FUSION34).0 == x3 + c(UP4).1;
        ok.then_some(Self { convs, act })
    }

    /// Channels of stage 3's output, which the fusion reads.
    pub fn input_channels(&self) -> usize {
        self.convs[CONV4A].inputs
    }

    /// Channels of the fused 1/8 map it makes.
    pub fn output_channels(&self) -> usize {
        self.convs[FUSION34].outputs
    }
}
