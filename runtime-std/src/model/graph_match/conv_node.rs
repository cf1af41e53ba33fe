//! Reading a graph's 3x3 convolution nodes into the native kernels' packed
//! form.

use tract_onnx::pb;
use tract_onnx::prelude::InferenceModel;

use super::graph_const::{constant, constant_of_any_shape};
use crate::native::conv3x3::{PackedConv, TAPS};

/// Side of the native convolutions' kernels.
const KERNEL: i64 = 3;

/// A 3x3 convolution, stride 1, padding 1, `inputs -> outputs` channels,
/// with bias.
pub(crate) fn conv(
    node: &pb::NodeProto,
    inputs: usize,
    outputs: usize,
    model: &InferenceModel,
) -> Option<PackedConv> {
    if node.op_type != "Conv" || node.input.len() != 3 {
        return None;
    }
    let attributes_ok = node.attribute.iter().all(|a| match a.name.as_str() {
        "kernel_shape" => a.ints == [KERNEL, KERNEL],
        "pads" => a.ints == [1, 1, 1, 1],
        "strides" | "dilations" => a.ints == [1, 1],
        "group" => a.i == 1,
        "auto_pad" => a.s == b"NOTSET",
        _ => false,
    });
    let padded = node.attribute.iter().any(|a| a.name == "pads");
    if !attributes_ok || !padded {
        return None;
    }
    let side = KERNEL as usize;
    let weights = constant(model, &node.input[1], &[outputs, inputs, side, side])?;
    let bias = constant(model, &node.input[2], &[outputs])?;
    debug_assert_eq!(weights.len(), outputs * inputs * TAPS);
    PackedConv::new(inputs, outputs, &weights, &bias)
}

/// As [`conv`], with the channel counts read from the weights' shape.
pub(crate) fn conv3x3(node: &pb::NodeProto, model: &InferenceModel) -> Option<PackedConv> {
    let (dims, _) = constant_of_any_shape(model, node.input.get(1)?)?;
    match dims[..] {
        [outputs, inputs, _, _] => conv(node, inputs, outputs, model),
        _ => None,
    }
}
