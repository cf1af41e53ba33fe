//! The stem's weights as bytes, for compiled models (whose graph starts
//! after the stem): little-endian f32 values, the normalisation's epsilon,
//! scale and bias, then each convolution's weights (ONNX order,
//! `outputs x inputs x 3 x 3`) and biases, two or three stages
//! ([`STAGES`]); the length tells how many.

use super::weights::{InstanceNorm, StemWeights, REQUIRED_STAGES, STAGES};
use crate::native::conv3x3::{PackedConv, TAPS};

/// Bytes of one f32.
const F32_BYTES: usize = 4;
/// Values of the normalisation.
const NORM_VALUES: usize = 3;

/// Input and output channels of the convolutions of `stages` stages.
fn convs(stages: usize) -> impl Iterator<Item = (usize, usize)> {
    STAGES[..stages]
        .iter()
        .flat_map(|&(inputs, channels)| [(inputs, channels), (channels, channels)])
}

/// Values stored for a stem of `stages` stages.
fn value_count(stages: usize) -> usize {
    NORM_VALUES + convs(stages).map(|(i, o)| o * i * TAPS + o).sum::<usize>()
}

/// The bytes of `weights`.
pub(crate) fn to_bytes(weights: &StemWeights) -> Vec<u8> {
    let mut values = Vec::with_capacity(value_count(weights.stages()));
    values.extend(weights.norm.parameters());
    for conv in &weights.layers {
        values.extend(conv.onnx_values());
    }
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Weights from [`to_bytes`]; `None` for a length that is no stem's.
pub(crate) fn from_bytes(bytes: &[u8]) -> Option<StemWeights> {
    let stages =
        (REQUIRED_STAGES..=STAGES.len()).find(|&s| bytes.len() == value_count(s) * F32_BYTES)?;
    let values: Vec<f32> = bytes
        .chunks_exact(F32_BYTES)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    let (norm, mut rest) = values.split_at(NORM_VALUES);
    let mut layers = Vec::new();
    for (inputs, outputs) in convs(stages) {
        let (weights, tail) = rest.split_at(outputs * inputs * TAPS);
        let (bias, tail) = tail.split_at(outputs);
        layers.push(PackedConv::new(inputs, outputs, weights, bias)?);
        rest = tail;
    }
    Some(StemWeights {
        norm: InstanceNorm::new(norm[0], norm[1], norm[2]),
        layers,
    })
}
