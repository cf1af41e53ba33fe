//! The normal head's weights as bytes, for compiled models: the head's
//! input channel count `c` (little-endian u32), then little-endian f32
//! values: the LeakyReLU slope, the normalisation's epsilon, and each
//! convolution's weights (ONNX order, `outputs x inputs x 3 x 3`) and
//! biases, in [`HeadWeights::layers`] order.

use liftfeat_core::NORMAL_CHANNELS;

use super::weights::{HeadWeights, LAYERS};
use crate::native::conv3x3::{Activation, PackedConv, TAPS};

/// Bytes of one f32 or u32.
const WORD: usize = 4;
/// Steps of the head, each with two convolutions.
const STEPS: usize = LAYERS / 2;

/// Input and output channels of the head's convolutions for `c` input
/// channels: each step upsamples `x` channels, halves them, and maps the
/// concatenation to half of `x` (to the normals' 3 at the last step).
fn shapes(c: usize) -> Option<[(usize, usize); LAYERS]> {
    let mut out = [(0, 0); LAYERS];
    let mut x = c;
    for s in 0..STEPS {
        let half = x / 2;
        if half == 0 {
            return None;
        }
        let next = if s + 1 == STEPS {
            NORMAL_CHANNELS
        } else {
            half
        };
        out[2 * s] = (x, half);
        out[2 * s + 1] = (x + half, next);
        x = next;
    }
    Some(out)
}

/// The bytes of `weights`.
pub(crate) fn to_bytes(weights: &HeadWeights) -> Vec<u8> {
    let c = weights.input_channels() as u32;
    let mut out = c.to_le_bytes().to_vec();
    let mut values = vec![weights.act.slope, weights.epsilon];
    for conv in &weights.layers {
        values.extend(conv.onnx_values());
    }
    out.extend(values.iter().flat_map(|v| v.to_le_bytes()));
    out
}

/// Weights from [`to_bytes`]; `None` for bytes that are no head's.
pub(crate) fn from_bytes(bytes: &[u8]) -> Option<HeadWeights> {
    let (c, rest) = bytes.split_first_chunk::<WORD>()?;
    let shapes = shapes(usize::try_from(u32::from_le_bytes(*c)).ok()?)?;
    // Checked: the channel count is read from the file.
    let count = shapes.iter().try_fold(2usize, |n, (i, o)| {
        o.checked_mul(*i)?
            .checked_mul(TAPS)?
            .checked_add(*o)?
            .checked_add(n)
    })?;
    if Some(rest.len()) != count.checked_mul(WORD) {
        return None;
    }
    let values: Vec<f32> = rest
        .chunks_exact(WORD)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    let (&[slope, epsilon], mut rest) = values.split_first_chunk::<2>()?;
    let mut layers = Vec::with_capacity(LAYERS);
    for (inputs, outputs) in shapes {
        let (weights, tail) = rest.split_at(outputs * inputs * TAPS);
        let (bias, tail) = tail.split_at(outputs);
        layers.push(PackedConv::new(inputs, outputs, weights, bias)?);
        rest = tail;
    }
    Some(HeadWeights {
        layers: layers.try_into().ok()?,
        act: Activation::leaky(slope)?,
        epsilon: Some(epsilon).filter(|e| *e > 0.0)?,
    })
}
