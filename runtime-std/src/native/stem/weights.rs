//! What the native stem computes with: the input normalisation and the
//! packed convolutions of its stages (found in a graph by
//! `crate::model::graph_match::stem`, stored by [`super::file`]).

use liftfeat_core::view::GridSize;

use crate::native::conv3x3::{Layout, PackedConv};

/// Input and output channels of stages 1-3 (conv1, conv2, conv3).
pub(crate) const STAGES: [(usize, usize); 3] = [(1, 24), (24, 24), (24, 64)];
/// Stages a graph's stem must have; the next one is taken where it matches.
pub(crate) const REQUIRED_STAGES: usize = 2;
/// Convolutions per stage.
pub(crate) const STAGE_CONVS: usize = 2;

/// The graph's input normalisation: `(x - mean) / sqrt(var + eps) * scale + bias`
/// over the whole image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct InstanceNorm {
    epsilon: f32,
    scale: f32,
    bias: f32,
}

impl InstanceNorm {
    /// The normalisation with these parameters.
    pub fn new(epsilon: f32, scale: f32, bias: f32) -> Self {
        Self {
            epsilon,
            scale,
            bias,
        }
    }

    /// `[epsilon, scale, bias]`.
    pub fn parameters(&self) -> [f32; 3] {
        [self.epsilon, self.scale, self.bias]
    }

    /// Normalises `image` into the interior of `out` (one channel, `layout`).
    pub fn apply(&self, image: &[f32], out: &mut [f32], layout: &Layout) {
        let n = image.len().max(1) as f64;
        let mean = image.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
        let var = image
            .iter()
            .map(|&v| (f64::from(v) - mean).powi(2))
            .sum::<f64>()
            / n;
        let gain = f64::from(self.scale) / (var + f64::from(self.epsilon)).sqrt();
        let offset = f64::from(self.bias) - mean * gain;
        let (gain, offset) = (gain as f32, offset as f32);
        for (y, row) in image.chunks_exact(layout.width).enumerate() {
            let at = layout.index(0, y as isize, 0);
            for (o, &v) in out[at..at + layout.width].iter_mut().zip(row) {
                *o = v.mul_add(gain, offset);
            }
        }
    }
}

/// Everything the stem computes with.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct StemWeights {
    /// The input normalisation.
    pub norm: InstanceNorm,
    /// conv1a, conv1b, conv2a, conv2b, and conv3a, conv3b where the stem
    /// has its third stage.
    pub layers: Vec<PackedConv>,
}

impl StemWeights {
    /// Stages: two or three.
    pub fn stages(&self) -> usize {
        self.layers.len() / STAGE_CONVS
    }

    /// Shape of the stem's output for network input `input`.
    pub fn output_shape(&self, input: GridSize) -> [usize; 4] {
        let scale = 1 << self.stages();
        let channels = self.layers.last().map_or(0, |l| l.outputs);
        [1, channels, input.height / scale, input.width / scale]
    }
}
