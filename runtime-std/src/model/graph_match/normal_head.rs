//! Finding the normal head ([`crate::native::normal_head`]) in an ONNX
//! graph, reading its weights, and splitting the graph around it.
//!
//! The head is recognised by its exported form, not by a pattern per
//! operator: its nodes are those under the `/depth_head/` scope that the
//! exporter gives them, and a digest of everything they compute with
//! except the convolution weights (operators, attributes, wiring, every
//! other constant; [`fingerprint`]) must equal the digest of the form that
//! `tools/liftfeat/export.py` writes ([`FORMS`]). Any other form,
//! an int8 graph for one, is left to tract.

use std::collections::HashSet;

use liftfeat_core::view::GridSize;
use liftfeat_core::NORMAL_CHANNELS;
use tract_onnx::pb;
use tract_onnx::prelude::{Datum, InferenceFact, InferenceModel, OutletId, TractResult};

use super::fingerprint::{clip_min, constants, fingerprint, hex, leaky_slope, Region};
use super::graph_const::{constant, constant_of_any_shape};
use crate::model::NORMALS_NAME;
use crate::native::conv3x3::{PackedConv, TAPS};
use crate::native::normal_head::{input_shape, output_shape, HeadWeights, LAYERS};

/// Scope of the head's nodes in the exported graph.
const SCOPE: &str = "/depth_head/";
/// The forms of the head that are run natively, by the SHA-256 of their
/// [`fingerprint`]. When the exporter changes the head,
/// `graph_match::tests::the_exported_forms_are_recognised` prints the new
/// digest.
const FORMS: [(&str, Form); 2] = [
    (
        "180e595f5084c077da304bde85884ecb56756e590a3b40519d37c074ec729552",
        Form::Direct,
    ),
    (
        "5a734ed194cddbfa2229057ee6f630608ebfdc856260a681abd0426a0dfaddf3",
        Form::Plain,
    ),
];

/// How an exported graph writes the head.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Form {
    /// `tools/liftfeat/export.py` (the default model): upsampling as
    /// slices, weighted sums and an interleave (`upsample2x_separable`),
    /// and the full-resolution step as sums of narrow convolutions
    /// (`export_direct.py`).
    Direct,
    /// PyTorch's own export of the module: `Resize` (linear, half-pixel)
    /// and one node per convolution, as in the seeded parity fixture.
    Plain,
}

/// Side of the head's convolution kernels.
const KERNEL: usize = 3;
/// Convolutions of the direct form, in graph order: upsampleDa,
/// convDepa, upsampleDb, convDepb as one node each, then the
/// full-resolution step as sums of narrow convolutions: each half of
/// upsampleDc over three input chunks, and convDepc over five.
const PLAIN_CONVS: usize = 4;
/// Chunks of each of upsampleDc's two halves, and of convDepc.
const DC_HALF_CHUNKS: usize = 3;
const DC_HALVES: usize = 2;
const DEPC_CHUNKS: usize = 5;
/// Every convolution node of the direct form.
const CONV_NODES: usize = PLAIN_CONVS + DC_HALVES * DC_HALF_CHUNKS + DEPC_CHUNKS;

/// Where the head sits in tract's graph.
#[derive(Clone, Copy, Debug)]
pub(crate) struct HeadCut {
    /// The head's input tensor.
    pub input: OutletId,
    /// Its output, the `normals` graph output.
    pub output: OutletId,
}

/// The head's weights and place, if the graph has the exported head and
/// nothing outside it reads its inner tensors; `None` otherwise.
pub(crate) fn find(
    proto: &pb::ModelProto,
    model: &InferenceModel,
) -> Option<(HeadWeights, HeadCut)> {
    let graph = proto.graph.as_ref()?;
    let region = region(graph)?;
    let digest = hex(&fingerprint(graph, &region, is_weight));
    let form = FORMS.iter().find(|(d, _)| *d == digest)?.1;
    let weights = weights(&region, form, model)?;
    let cut = HeadCut {
        input: model.find_outlet_label(region.inputs[0])?,
        output: model.find_outlet_label(NORMALS_NAME)?,
    };
    Some((weights, cut))
}

/// The head's nodes and input, if they form a closed region that makes
/// `normals` from a single tensor.
fn region(graph: &pb::GraphProto) -> Option<Region<'_>> {
    let nodes: Vec<&pb::NodeProto> = graph
        .node
        .iter()
        .filter(|n| n.name.starts_with(SCOPE))
        .collect();
    let made: HashSet<&str> = nodes
        .iter()
        .flat_map(|n| n.output.iter().map(String::as_str))
        .collect();
    if !made.contains(NORMALS_NAME) || !graph.output.iter().any(|o| o.name == NORMALS_NAME) {
        return None;
    }
    let constants = constants(graph);
    let mut outside: HashSet<&str> = HashSet::new();
    for node in &nodes {
        for input in node.input.iter().filter(|i| !i.is_empty()) {
            if !made.contains(input.as_str()) && !constants.contains_key(input.as_str()) {
                outside.insert(input);
            }
        }
    }
    let input = match outside.into_iter().collect::<Vec<_>>()[..] {
        [one] => one,
        _ => return None,
    };
    // Nothing else reads the head's inner tensors.
    let leaks = graph
        .node
        .iter()
        .filter(|n| !n.name.starts_with(SCOPE))
        .flat_map(|n| n.input.iter())
        .chain(graph.output.iter().map(|o| &o.name))
        .any(|t| made.contains(t.as_str()) && t != NORMALS_NAME);
    (!leaks).then_some(Region {
        nodes,
        inputs: vec![input],
    })
}

/// A `Conv` node's weights and bias: only their shapes are fingerprinted.
fn is_weight(node: &pb::NodeProto, slot: usize) -> bool {
    node.op_type == "Conv" && slot > 0
}

/// One convolution node's weights (`outputs x inputs x 3 x 3`) and bias.
struct NodeConv {
    outputs: usize,
    inputs: usize,
    weights: Vec<f32>,
    bias: Option<Vec<f32>>,
}

/// The weights of a region whose fingerprint is that of `form`.
fn weights(region: &Region<'_>, form: Form, model: &InferenceModel) -> Option<HeadWeights> {
    let convs: Vec<NodeConv> = region
        .nodes
        .iter()
        .filter(|n| n.op_type == "Conv")
        .map(|n| node_conv(n, model))
        .collect::<Option<_>>()?;
    let single = |c: &NodeConv| summed(std::slice::from_ref(c), c.outputs);
    let layers: Vec<PackedConv> = match form {
        Form::Plain if convs.len() == LAYERS => convs.iter().map(single).collect::<Option<_>>()?,
        Form::Direct if convs.len() == CONV_NODES => {
            let (plain, rest) = convs.split_at(PLAIN_CONVS);
            let (dc, depc) = rest.split_at(DC_HALVES * DC_HALF_CHUNKS);
            let mut layers: Vec<PackedConv> = plain.iter().map(single).collect::<Option<_>>()?;
            let halves: Vec<&[NodeConv]> = dc.chunks(DC_HALF_CHUNKS).collect();
            layers.push(stacked(&halves)?);
            layers.push(summed(depc, NORMAL_CHANNELS)?);
            layers
        }
        _ => return None,
    };
    let act = leaky_slope(region)?;
    let epsilon = clip_min(region, model)?;
    Some(HeadWeights {
        layers: layers.try_into().ok()?,
        act,
        epsilon,
    })
}

/// A `Conv` node's 3x3 weights and bias (the fingerprint has fixed its
/// stride, padding and the weights' shapes).
fn node_conv(node: &pb::NodeProto, model: &InferenceModel) -> Option<NodeConv> {
    let (dims, weights) = constant_of_any_shape(model, node.input.get(1)?)?;
    let [outputs, inputs, kh, kw] = dims[..] else {
        return None;
    };
    if (kh, kw) != (KERNEL, KERNEL) {
        return None;
    }
    let bias = match node.input.get(2) {
        Some(b) if !b.is_empty() => Some(constant(model, b, &[outputs])?),
        _ => None,
    };
    Some(NodeConv {
        outputs,
        inputs,
        weights,
        bias,
    })
}

/// One convolution that sums `chunks` over consecutive input channels;
/// only the first has a bias.
fn summed(chunks: &[NodeConv], outputs: usize) -> Option<PackedConv> {
    let first = chunks.first()?;
    let bias = first.bias.clone()?;
    if chunks[1..]
        .iter()
        .any(|c| c.bias.is_some() || c.outputs != outputs)
    {
        return None;
    }
    let inputs: usize = chunks.iter().map(|c| c.inputs).sum();
    let mut weights = vec![0.0; outputs * inputs * TAPS];
    let mut offset = 0;
    for chunk in chunks {
        for o in 0..outputs {
            for i in 0..chunk.inputs {
                let from = (o * chunk.inputs + i) * TAPS;
                let to = (o * inputs + offset + i) * TAPS;
                weights[to..to + TAPS].copy_from_slice(&chunk.weights[from..from + TAPS]);
            }
        }
        offset += chunk.inputs;
    }
    PackedConv::new(inputs, outputs, &weights, &bias)
}

/// One convolution whose output channels are those of `parts`, in order.
fn stacked(parts: &[&[NodeConv]]) -> Option<PackedConv> {
    let convs: Vec<PackedConv> = parts
        .iter()
        .map(|p| summed(p, p.first()?.outputs))
        .collect::<Option<_>>()?;
    let inputs = convs.first()?.inputs;
    if convs.iter().any(|c| c.inputs != inputs) {
        return None;
    }
    let mut weights = Vec::new();
    let mut bias = Vec::new();
    for c in &convs {
        let values: Vec<f32> = c.onnx_values().collect();
        let (w, b) = values.split_at(c.outputs * inputs * TAPS);
        weights.extend_from_slice(w);
        bias.extend_from_slice(b);
    }
    PackedConv::new(inputs, bias.len(), &weights, &bias)
}

/// The graph up to the head's input, and the graph from the head's input
/// and output on (its other outputs), for `input`. `None` for the second
/// when it would still need the graph's own input.
pub(crate) fn split(
    model: &InferenceModel,
    cut: HeadCut,
    channels: usize,
    input: GridSize,
) -> TractResult<Option<(InferenceModel, InferenceModel)>> {
    let Some(after) = after(model, cut, channels, input)? else {
        return Ok(None);
    };
    Ok(Some((before(model, cut)?, after)))
}

/// The graph up to the head's input.
pub(crate) fn before(model: &InferenceModel, cut: HeadCut) -> TractResult<InferenceModel> {
    let mut before = model.clone();
    before.select_output_outlets(&[cut.input])?;
    before.into_compact()
}

/// The graph from the head's input and output on (its other outputs), for
/// `input`; `None` when it would still need the graph's own input.
pub(crate) fn after(
    model: &InferenceModel,
    cut: HeadCut,
    channels: usize,
    input: GridSize,
) -> TractResult<Option<InferenceModel>> {
    let mut after = model.clone();
    let outputs: Vec<OutletId> = after
        .output_outlets()?
        .iter()
        .copied()
        .filter(|o| *o != cut.output)
        .collect();
    after.set_input_outlets(&[cut.input, cut.output])?;
    after.select_output_outlets(&outputs)?;
    let mut after = after.into_compact()?;
    let f32_fact = |shape: [usize; 4]| InferenceFact::dt_shape(f32::datum_type(), shape);
    after.set_input_fact(0, f32_fact(input_shape(channels, input)))?;
    after.set_input_fact(1, f32_fact(output_shape(input)))?;
    let reads_the_input = after
        .nodes()
        .iter()
        .filter(|n| n.inputs.is_empty() && n.op.name() == "Source")
        .count()
        > 2;
    Ok((!reads_the_input).then_some(after))
}

/// The hex digest of the graph's head region, if it has one: what
/// [`FORMS`] must list for this graph's head to be taken.
#[cfg(test)]
pub(crate) fn region_digest(proto: &pb::ModelProto) -> Option<String> {
    let graph = proto.graph.as_ref()?;
    Some(hex(&fingerprint(graph, &region(graph)?, is_weight)))
}

/// The form with this digest.
#[cfg(test)]
pub(crate) fn form_of(digest: &str) -> Option<Form> {
    FORMS.iter().find(|(d, _)| *d == digest).map(|f| f.1)
}
