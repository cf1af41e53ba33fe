//! Finding the stem's chain at the start of an ONNX graph, reading its
//! weights, and cutting the graph so that tract starts after it.

use std::collections::HashMap;

use liftfeat_core::view::GridSize;
use tract_onnx::pb;
use tract_onnx::prelude::{Datum, InferenceFact, InferenceModel, OutletId, TractResult};

use super::super::conv3x3::{Layout, PackedConv, TAPS};
use super::super::graph_const::constant;
use crate::model::INPUT_NAME;

/// ONNX's default InstanceNormalization epsilon.
const DEFAULT_EPSILON: f32 = 1e-5;
/// Side of the stem's convolution kernels.
const KERNEL: i64 = 3;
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
    Some(InstanceNorm {
        epsilon,
        scale: scale[0],
        bias: bias[0],
    })
}

/// A 3x3 convolution, stride 1, padding 1, `inputs -> outputs` channels,
/// with bias.
fn conv(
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
