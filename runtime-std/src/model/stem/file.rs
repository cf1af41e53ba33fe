//! The stem's weights as bytes, for compiled models (whose graph starts
//! after the stem): little-endian f32 values, the normalisation's epsilon,
//! scale and bias, then each convolution's weights (ONNX order,
//! `24 x inputs x 3 x 3`) and its 24 biases.

use super::super::conv3x3::{PackedConv, TAPS};
use super::graph::{InstanceNorm, StemWeights, CONVS, LAYER_INPUTS};
use super::CHANNELS;

/// Bytes of one f32.
const F32_BYTES: usize = 4;
/// Values of the normalisation.
const NORM_VALUES: usize = 3;

/// Values stored for `weights`.
fn value_count() -> usize {
    NORM_VALUES
        + LAYER_INPUTS
            .iter()
            .map(|i| CHANNELS * i * TAPS + CHANNELS)
            .sum::<usize>()
}

/// The bytes of `weights`.
pub(crate) fn to_bytes(weights: &StemWeights) -> Vec<u8> {
    let mut values = Vec::with_capacity(value_count());
    values.extend(weights.norm.parameters());
    for conv in &weights.layers {
        for o in 0..conv.outputs {
            for i in 0..conv.inputs {
                for k in 0..TAPS {
                    values.push(conv.weight(o, i, k / 3, k % 3));
                }
            }
        }
        values.extend_from_slice(&conv.bias);
    }
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Weights from [`to_bytes`]; `None` for a wrong length.
pub(crate) fn from_bytes(bytes: &[u8]) -> Option<StemWeights> {
    if bytes.len() != value_count() * F32_BYTES {
        return None;
    }
    let values: Vec<f32> = bytes
        .chunks_exact(F32_BYTES)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    let (norm, mut rest) = values.split_at(NORM_VALUES);
    let mut layers = Vec::with_capacity(CONVS);
    for inputs in LAYER_INPUTS {
        let (weights, tail) = rest.split_at(CHANNELS * inputs * TAPS);
        let (bias, tail) = tail.split_at(CHANNELS);
        layers.push(PackedConv::new(inputs, CHANNELS, weights, bias)?);
        rest = tail;
    }
    Some(StemWeights {
        norm: InstanceNorm::new(norm[0], norm[1], norm[2]),
        layers: layers.try_into().ok()?,
    })
}
