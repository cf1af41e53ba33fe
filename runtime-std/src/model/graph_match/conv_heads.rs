//! Finding the keypoint and descriptor heads ([`crate::native::conv_heads`])
//! in an ONNX graph, reading their weights, and cutting the graph after the
//! native normal head so that tract starts from the raw descriptors.
//!
//! A head is recognised by the scope the exporter gives its nodes and by
//! its form: a chain of 3x3 convolutions (stride 1, padding 1, with bias:
//! the batch norms folded in), each maybe followed by a ReLU, that starts
//! at the normal head's input and whose inner tensors nothing else reads.
//! The keypoint head must end in the `logits` output; the descriptor head
//! in a tensor that only the graph reads on (the lifting).

use std::collections::HashMap;

use tract_onnx::pb;
use tract_onnx::prelude::{Datum, InferenceFact, InferenceModel, OutletId, TractResult};

use super::conv_node::conv3x3;
use crate::model::{DESCRIPTORS_NAME, LOGITS_NAME};
use crate::native::conv3x3::Activation;
use crate::native::conv_heads::{Chain, HeadsWeights, Layer};

/// Scope of the keypoint head's nodes in the exported graph.
const KEYPOINT_SCOPE: &str = "/keypoint_head/";
/// Scope of the descriptor head's nodes.
const DESCRIPTOR_SCOPE: &str = "/descriptor_head/";

/// Where the heads sit in tract's graph.
#[derive(Clone, Copy, Debug)]
pub(crate) struct HeadsCut {
    /// The descriptor head's output, which the lifting reads.
    pub raw_descriptors: OutletId,
    /// The `descriptors` output.
    pub descriptors: OutletId,
}

/// Both heads' weights and place, if both read `features` as chains of
/// the exported form; `None` otherwise (tract then runs them).
pub(crate) fn find(
    proto: &pb::ModelProto,
    model: &InferenceModel,
    features: OutletId,
) -> Option<(HeadsWeights, HeadsCut)> {
    let graph = proto.graph.as_ref()?;
    let features = model.outlet_label(features)?;
    let mut readers: HashMap<&str, usize> = HashMap::new();
    for node in &graph.node {
        for input in node.input.iter().filter(|i| !i.is_empty()) {
            *readers.entry(input.as_str()).or_default() += 1;
        }
    }
    let outputs: Vec<&str> = graph.output.iter().map(|o| o.name.as_str()).collect();
    let context = Context {
        graph,
        model,
        readers,
        outputs,
    };
    let (keypoints, logits) = context.chain(KEYPOINT_SCOPE, features)?;
    let (descriptors, raw) = context.chain(DESCRIPTOR_SCOPE, features)?;
    let ends_right = logits == LOGITS_NAME && !context.outputs.contains(&raw);
    if !ends_right {
        return None;
    }
    let cut = HeadsCut {
        raw_descriptors: model.find_outlet_label(raw)?,
        descriptors: model.find_outlet_label(DESCRIPTORS_NAME)?,
    };
    Some((HeadsWeights::new(keypoints, descriptors)?, cut))
}

/// What matching a chain looks at.
struct Context<'a> {
    graph: &'a pb::GraphProto,
    model: &'a InferenceModel,
    /// How many node inputs read each tensor.
    readers: HashMap<&'a str, usize>,
    /// The graph's outputs.
    outputs: Vec<&'a str>,
}

impl<'a> Context<'a> {
    /// The chain of the nodes under `scope`, in graph order, from `input`;
    /// with the tensor it ends in.
    fn chain(&self, scope: &str, input: &'a str) -> Option<(Chain, &'a str)> {
        let nodes: Vec<&pb::NodeProto> = self
            .graph
            .node
            .iter()
            .filter(|n| n.name.starts_with(scope))
            .collect();
        let mut at: &str = input;
        let mut layers = Vec::new();
        let mut rest = nodes.as_slice();
        while let Some((conv_node, tail)) = rest.split_first() {
            if !self.reads_only(conv_node, at) || conv_node.op_type != "Conv" {
                return None;
            }
            let conv = conv3x3(conv_node, self.model)?;
            at = self.inner(conv_node, at == input)?;
            rest = tail;
            let act = match rest.split_first() {
                Some((relu, tail)) if relu.op_type == "Relu" && self.reads_only(relu, at) => {
                    at = self.inner(relu, false)?;
                    rest = tail;
                    Activation::RELU
                }
                _ => Activation::IDENTITY,
            };
            layers.push(Layer { conv, act });
        }
        Some((Chain::new(layers)?, at))
    }

    /// Whether `node`'s data input is `tensor`, with one output.
    fn reads_only(&self, node: &pb::NodeProto, tensor: &str) -> bool {
        node.input.first().map(String::as_str) == Some(tensor) && node.output.len() == 1
    }

    /// `node`'s output, after checking that the tensor it read (unless
    /// `first`: the shared feature map) has no other reader and is no
    /// graph output.
    fn inner(&self, node: &'a pb::NodeProto, first: bool) -> Option<&'a str> {
        let read = node.input.first()?.as_str();
        let alone = self.readers.get(read) == Some(&1) && !self.outputs.contains(&read);
        (first || alone).then(|| node.output[0].as_str())
    }
}

/// The graph after the native heads: from the raw descriptors and the
/// normals (`normals`, the normal head's output), of `shapes`, to
/// `descriptors`; `None` if it still reads anything else.
pub(crate) fn after(
    model: &InferenceModel,
    cut: HeadsCut,
    normals: OutletId,
    shapes: [[usize; 4]; 2],
) -> TractResult<Option<InferenceModel>> {
    let mut after = model.clone();
    after.set_input_outlets(&[cut.raw_descriptors, normals])?;
    after.select_output_outlets(&[cut.descriptors])?;
    let mut after = after.into_compact()?;
    for (slot, shape) in shapes.into_iter().enumerate() {
        after.set_input_fact(slot, InferenceFact::dt_shape(f32::datum_type(), shape))?;
    }
    let sources = after
        .nodes()
        .iter()
        .filter(|n| n.inputs.is_empty() && n.op.name() == "Source")
        .count();
    Ok((sources == 2).then_some(after))
}
