//! Finding the lifting ([`crate::native::lifting`]) in an ONNX graph and
//! reading its weights.
//!
//! The lifting is everything the graph computes from the raw descriptors
//! and the normals to the `descriptors` output: the per-cell regrouping of
//! both, the 3D-GFL module and the final L2 normalisation. It is
//! recognised by its exported form: a digest of what those nodes compute
//! with except the dense layers' weights and biases ([`fingerprint`]) must
//! equal the digest of a form the native lifting implements ([`FORMS`]).
//! Any other form is left to tract.

use liftfeat_core::{CELL, NORMAL_CHANNELS};
use tract_onnx::pb;
use tract_onnx::prelude::InferenceModel;

use super::fingerprint::{
    backward_region, clip_min, constants, fingerprint, hex, Constant, Region,
};
use super::graph_const::constant_of_any_shape;
use crate::model::{DESCRIPTORS_NAME, NORMALS_NAME};
use crate::native::lifting::linear::Linear;
use crate::native::lifting::{Attention, LiftingWeights, DENC, NENC};

/// The forms of the lifting that are run natively, by the SHA-256 of their
/// [`fingerprint`]: that of `tools/liftfeat/export.py` (any input size).
/// PyTorch's own export fixes the input size in its reshapes and is left
/// to tract. When the exporter changes the lifting, `graph_match::tests`
/// prints the new digest.
const FORMS: [&str; 1] = ["f24923701fddf248156297d348458511c8730aa5e1654e252bed4321b4277ff5"];

/// Dense layers per attention layer: query, key, value, projection, and
/// the feed-forward's two.
const PER_LAYER: usize = 6;

/// The lifting's weights, if the graph computes `descriptors` from `raw`
/// (the raw descriptors) and the normals in a known form; `None` otherwise.
pub(crate) fn find(
    proto: &pb::ModelProto,
    model: &InferenceModel,
    raw: &str,
) -> Option<LiftingWeights> {
    let graph = proto.graph.as_ref()?;
    let region = backward_region(graph, DESCRIPTORS_NAME, &[raw, NORMALS_NAME])?;
    if !FORMS.contains(&hex(&fingerprint(graph, &region, is_weight)).as_str()) {
        return None;
    }
    weights(graph, &region, model)
}

/// The digest of the graph's lifting from `raw`, if it has one: what
/// [`FORMS`] must list for it to be taken.
#[cfg(test)]
pub(crate) fn region_digest(proto: &pb::ModelProto, raw: &str) -> Option<String> {
    let graph = proto.graph.as_ref()?;
    let region = backward_region(graph, DESCRIPTORS_NAME, &[raw, NORMALS_NAME])?;
    Some(hex(&fingerprint(graph, &region, is_weight)))
}

/// A dense layer's weights and bias: only their shapes are fingerprinted.
fn is_weight(node: &pb::NodeProto, slot: usize) -> bool {
    match node.op_type.as_str() {
        "MatMul" => slot == 1,
        "Add" => true,
        _ => false,
    }
}

/// The weights of a region whose fingerprint is a known form: its MatMul
/// nodes in graph order, each with the Add of its bias.
fn weights(
    graph: &pb::GraphProto,
    region: &Region<'_>,
    model: &InferenceModel,
) -> Option<LiftingWeights> {
    let constants = constants(graph);
    let bias_of = |matmul: &pb::NodeProto| -> Option<Vec<f32>> {
        let out = matmul.output.first()?;
        let add = region
            .nodes
            .iter()
            .find(|n| n.op_type == "Add" && n.input.contains(out))?;
        let bias = add.input.iter().find(|i| {
            *i != out && matches!(constants.get(i.as_str()), Some(Constant::Initializer(_)))
        })?;
        constant_of_any_shape(model, bias).map(|(_, v)| v)
    };
    let layers: Vec<Linear> = region
        .nodes
        .iter()
        .filter(|n| n.op_type == "MatMul")
        .map(|n| {
            let (dims, w) = constant_of_any_shape(model, n.input.get(1)?)?;
            let [inputs, outputs] = dims[..] else {
                return None;
            };
            Linear::new(inputs, outputs, w, bias_of(n)?)
        })
        .collect::<Option<_>>()?;
    if layers.len() < DENC + NENC || !(layers.len() - DENC - NENC).is_multiple_of(PER_LAYER) {
        return None;
    }
    let mut it = layers.into_iter();
    let mut take = || it.next();
    let denc = [take()?, take()?, take()?];
    let nenc = [take()?, take()?, take()?, take()?];
    let mut attention = Vec::new();
    while let Some(query) = take() {
        attention.push(Attention {
            query,
            key: take()?,
            value: take()?,
            proj: take()?,
            ffn_in: take()?,
            ffn_out: take()?,
        });
    }
    let epsilon = clip_min(region, model)?;
    let normals = NORMAL_CHANNELS * CELL * CELL;
    LiftingWeights::new(denc, nenc, attention, epsilon, normals)
}
