//! Recognising a part of an exported graph by its form: a digest of what
//! its nodes compute with, apart from the values of its weights.

use std::collections::{HashMap, HashSet};

use sha2::{Digest, Sha256};
use tract_onnx::pb;
use tract_onnx::prelude::InferenceModel;

use super::graph_const::constant;
use crate::native::conv3x3::Activation;

/// Some of a graph's nodes, in graph order, that compute from `inputs`
/// (tensors from outside them that are not constants).
pub(crate) struct Region<'a> {
    pub nodes: Vec<&'a pb::NodeProto>,
    pub inputs: Vec<&'a str>,
}

/// The nodes `output` needs, back to `inputs`, in graph order; `None` if
/// they need any other tensor that is not a constant (the graph's input,
/// for one).
pub(crate) fn backward_region<'a>(
    graph: &'a pb::GraphProto,
    output: &'a str,
    inputs: &[&'a str],
) -> Option<Region<'a>> {
    let made: HashMap<&str, &pb::NodeProto> = graph
        .node
        .iter()
        .flat_map(|n| n.output.iter().map(move |o| (o.as_str(), n)))
        .collect();
    let constants = constants(graph);
    let mut needed: HashSet<*const pb::NodeProto> = HashSet::new();
    let mut todo = vec![output];
    while let Some(tensor) = todo.pop() {
        if tensor.is_empty() || inputs.contains(&tensor) || constants.contains_key(tensor) {
            continue;
        }
        let node = made.get(tensor)?;
        if needed.insert(*node as *const pb::NodeProto) {
            todo.extend(node.input.iter().map(String::as_str));
        }
    }
    let nodes = graph
        .node
        .iter()
        .filter(|n| needed.contains(&(*n as *const pb::NodeProto)))
        .collect();
    Some(Region {
        nodes,
        inputs: inputs.to_vec(),
    })
}

/// A constant tensor of the graph: an initializer, or a `Constant` node.
pub(crate) enum Constant<'a> {
    Initializer(&'a pb::TensorProto),
    Node(&'a pb::NodeProto),
}

/// The graph's constant tensors by name.
pub(crate) fn constants(graph: &pb::GraphProto) -> HashMap<&str, Constant<'_>> {
    let initializers = graph
        .initializer
        .iter()
        .map(|t| (t.name.as_str(), Constant::Initializer(t)));
    let nodes = graph
        .node
        .iter()
        .filter(|n| n.op_type == "Constant" && n.input.is_empty() && n.output.len() == 1)
        .map(|n| (n.output[0].as_str(), Constant::Node(n)));
    initializers.chain(nodes).collect()
}

/// A digest of what the region computes with, apart from the values of its
/// weights: each node's operator, attributes and inputs (one of the
/// region's inputs by position, another node's output by position, or a
/// constant: its value, or only its type and shape where `is_weight(node,
/// input slot)` says it is a weight).
pub(crate) fn fingerprint(
    graph: &pb::GraphProto,
    region: &Region<'_>,
    is_weight: impl Fn(&pb::NodeProto, usize) -> bool,
) -> Vec<u8> {
    let constants = constants(graph);
    let mut position: HashMap<&str, (usize, usize)> = HashMap::new();
    for (n, node) in region.nodes.iter().enumerate() {
        for (slot, out) in node.output.iter().enumerate() {
            position.insert(out, (n, slot));
        }
    }
    let mut digest = Sha256::new();
    let mut put = |bytes: &[u8]| {
        digest.update((bytes.len() as u64).to_le_bytes());
        digest.update(bytes);
    };
    for node in &region.nodes {
        put(node.op_type.as_bytes());
        put(node.domain.as_bytes());
        let mut attributes: Vec<&pb::AttributeProto> = node.attribute.iter().collect();
        attributes.sort_by(|a, b| a.name.cmp(&b.name));
        for a in attributes {
            put(&attribute_bytes(a));
        }
        for (k, input) in node.input.iter().enumerate() {
            let what = if input.is_empty() {
                b"none".to_vec()
            } else if let Some(i) = region.inputs.iter().position(|r| r == input) {
                // The first input as a one-input region has always named it.
                match i {
                    0 => b"input".to_vec(),
                    i => format!("input {i}").into_bytes(),
                }
            } else if let Some((n, slot)) = position.get(input.as_str()) {
                format!("node {n} {slot}").into_bytes()
            } else if let Some(c) = constants.get(input.as_str()) {
                match c {
                    Constant::Initializer(t) => tensor_bytes(t, !is_weight(node, k)),
                    Constant::Node(n) => n.attribute.iter().flat_map(attribute_bytes).collect(),
                }
            } else {
                b"unknown".to_vec()
            };
            put(&what);
        }
        put(&(node.output.len() as u64).to_le_bytes());
    }
    digest.finalize().to_vec()
}

/// The bytes of an attribute, tensors included.
fn attribute_bytes(a: &pb::AttributeProto) -> Vec<u8> {
    let mut out = format!("{} {} {} {} ", a.name, a.r#type, a.f.to_bits(), a.i).into_bytes();
    out.extend_from_slice(&a.s);
    for v in &a.ints {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for v in &a.floats {
        out.extend_from_slice(&v.to_bits().to_le_bytes());
    }
    if let Some(t) = &a.t {
        out.extend(tensor_bytes(t, true));
    }
    for t in &a.tensors {
        out.extend(tensor_bytes(t, true));
    }
    out
}

/// A tensor's type and shape, and its values when `values`.
fn tensor_bytes(t: &pb::TensorProto, values: bool) -> Vec<u8> {
    let mut out = format!("tensor {} {:?} ", t.data_type, t.dims).into_bytes();
    if values {
        out.extend_from_slice(&t.raw_data);
        for v in &t.float_data {
            out.extend_from_slice(&v.to_bits().to_le_bytes());
        }
        for v in &t.int64_data {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for v in &t.int32_data {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for v in &t.double_data {
            out.extend_from_slice(&v.to_bits().to_le_bytes());
        }
    }
    out
}

/// Lower-case hex of `bytes`.
pub(crate) fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The lower bound of the region's one Clip (a normalisation's epsilon).
pub(crate) fn clip_min(region: &Region<'_>, model: &InferenceModel) -> Option<f32> {
    let clip = match region
        .nodes
        .iter()
        .filter(|n| n.op_type == "Clip")
        .collect::<Vec<_>>()[..]
    {
        [one] => *one,
        _ => return None,
    };
    let min = constant(model, clip.input.get(1)?, &[])?;
    min.first().copied().filter(|m| *m > 0.0)
}

/// The slope of the region's LeakyReLUs (all equal).
pub(crate) fn leaky_slope(region: &Region<'_>) -> Option<Activation> {
    /// ONNX's default LeakyRelu alpha.
    const DEFAULT_ALPHA: f32 = 0.01;
    let mut slopes = region
        .nodes
        .iter()
        .filter(|n| n.op_type == "LeakyRelu")
        .map(|n| {
            n.attribute
                .iter()
                .find(|a| a.name == "alpha")
                .map_or(DEFAULT_ALPHA, |a| a.f)
        });
    let first = slopes.next()?;
    if slopes.any(|s| s != first) {
        return None;
    }
    Activation::leaky(first)
}
