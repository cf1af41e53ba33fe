//! Finding the native stem's chain ([`crate::native::stem`]) at the start
//! of an ONNX graph, reading its weights, and cutting the graph so that
//! tract starts after it.

use std::collections::HashMap;

use tract_onnx::pb;
use tract_onnx::prelude::{Datum, InferenceFact, InferenceModel, OutletId, TractResult};

use super::conv_node::conv;
use super::graph_const::constant;
use crate::model::INPUT_NAME;
use crate::native::conv3x3::PackedConv;
use crate::native::stem::{InstanceNorm, StemWeights, REQUIRED_STAGES, STAGES, STAGE_CONVS};

/// ONNX's default InstanceNormalization epsilon.
const DEFAULT_EPSILON: f32 = 1e-5;
/// Side and stride of its poolings.
const POOL: i64 = 2;

/// The steps of one stage of the stem, in graph order: conv, ReLU, conv,
/// ReLU, 2x2 max pool (MODEL.md §2).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Step {
    /// A 3x3 convolution, stride 1, padding 1: the stage's first or second.
    Conv(usize),
    Relu,
    MaxPool,
}

/// One stage.
const STAGE: [Step; 5] = [
    Step::Conv(0),
    Step::Relu,
    Step::Conv(1),
    Step::Relu,
    Step::MaxPool,
];
/// The stem's weights and the graph tensor it produces, if the graph
/// starts with the input normalisation and [`REQUIRED_STAGES`] or more of
/// [`STAGES`], and nothing else reads their inner tensors; `None`
/// otherwise (tract then runs the whole graph).
pub(crate) fn find(
    proto: &pb::ModelProto,
    model: &InferenceModel,
) -> Option<(StemWeights, OutletId)> {
    let graph = proto.graph.as_ref()?;
    let mut readers: HashMap<&str, Vec<&pb::NodeProto>> = HashMap::new();
    for node in &graph.node {
        for input in node.input.iter().filter(|i| !i.is_empty()) {
            readers.entry(input.as_str()).or_default().push(node);
        }
    }
    let outputs: Vec<&str> = graph.output.iter().map(|o| o.name.as_str()).collect();
    let sole_reader = |tensor: &str| -> Option<&pb::NodeProto> {
        match readers.get(tensor).map(Vec::as_slice) {
            Some([node]) if !outputs.contains(&tensor) && node.output.len() == 1 => Some(node),
            _ => None,
        }
    };
    let norm_node = sole_reader(INPUT_NAME)?;
    let norm = instance_norm(norm_node, model)?;
    let mut tensor = norm_node.output[0].as_str();
    let mut layers = Vec::with_capacity(STAGES.len() * STAGE_CONVS);
    for (s, &(inputs, channels)) in STAGES.iter().enumerate() {
        // One stage from `tensor`: its two convolutions and its output.
        let stage = || -> Option<([PackedConv; STAGE_CONVS], &str)> {
            let mut convs = Vec::with_capacity(STAGE_CONVS);
            let mut at = tensor;
            for step in STAGE {
                let node = sole_reader(at)?;
                match step {
                    Step::Conv(k) => {
                        let from = if k == 0 { inputs } else { channels };
                        convs.push(conv(node, from, channels, model)?);
                    }
                    Step::Relu => (node.op_type == "Relu").then_some(())?,
                    Step::MaxPool => max_pool(node)?,
                }
                at = node.output[0].as_str();
            }
            Some((convs.try_into().ok()?, at))
        };
        match stage() {
            Some((convs, end)) if !outputs.contains(&end) => {
                layers.extend(convs);
                tensor = end;
            }
            _ if s >= REQUIRED_STAGES => break,
            _ => return None,
        }
    }
    let cut = model.find_outlet_label(tensor)?;
    Some((StemWeights { norm, layers }, cut))
}

/// `model` with `cut` (the stem's output, of `shape`) as its only input.
pub(crate) fn cut(
    mut model: InferenceModel,
    cut: OutletId,
    shape: [usize; 4],
) -> TractResult<InferenceModel> {
    let fact = InferenceFact::dt_shape(f32::datum_type(), shape);
    let source = model.add_source("stem", fact)?;
    for inlet in model.outlet_successors(cut).to_vec() {
        model.add_edge(source, inlet)?;
    }
    model.set_input_outlets(&[source])?;
    model.into_compact()
}

fn instance_norm(node: &pb::NodeProto, model: &InferenceModel) -> Option<InstanceNorm> {
    if node.op_type != "InstanceNormalization" || node.input.len() != 3 {
        return None;
    }
    let epsilon = match node.attribute.iter().find(|a| a.name == "epsilon") {
        Some(a) => a.f,
        None => DEFAULT_EPSILON,
    };
    let scale = constant(model, &node.input[1], &[1])?;
    let bias = constant(model, &node.input[2], &[1])?;
    Some(InstanceNorm::new(epsilon, scale[0], bias[0]))
}

/// A 2x2 max pool, stride 2, no padding.
fn max_pool(node: &pb::NodeProto) -> Option<()> {
    if node.op_type != "MaxPool" {
        return None;
    }
    let attributes_ok = node.attribute.iter().all(|a| match a.name.as_str() {
        "kernel_shape" | "strides" => a.ints == [POOL, POOL],
        "pads" => a.ints.iter().all(|&p| p == 0),
        "dilations" => a.ints == [1, 1],
        "ceil_mode" | "storage_order" => a.i == 0,
        "auto_pad" => a.s == b"NOTSET",
        _ => false,
    });
    let sized = node
        .attribute
        .iter()
        .any(|a| a.name == "kernel_shape" && a.ints == [POOL, POOL]);
    let strided = node
        .attribute
        .iter()
        .any(|a| a.name == "strides" && a.ints == [POOL, POOL]);
    (attributes_ok && sized && strided).then_some(())
}
