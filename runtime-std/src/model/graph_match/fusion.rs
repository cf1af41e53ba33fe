//! Finding stages 4-5 and the fusion ([`crate::native::fusion`]) in an
//! ONNX graph and reading their weights.
//!
//! The part is everything the graph computes from stage 3's output (the
//! native stem's) to the fused 1/8 map (the normal head's input). It is
//! recognised by its exported form: a digest of what those nodes compute
//! with except the convolution weights ([`fingerprint`]) must equal that
//! of `tools/liftfeat/export.py`'s form ([`FORMS`]), whose upsampling is
//! the exporter's `upsample2x_separable`. Any other form, PyTorch's own
//! export with `Resize` for one, is left to tract.

use tract_onnx::pb;
use tract_onnx::prelude::InferenceModel;

use super::conv_node::conv3x3;
use super::fingerprint::{backward_region, fingerprint, hex, leaky_slope};
use crate::native::conv3x3::PackedConv;
use crate::native::fusion::{FusionWeights, CONVS};

/// The forms run natively, by the SHA-256 of their [`fingerprint`]. When
/// the exporter changes this part, `graph_match::tests` prints the new
/// digest.
const FORMS: [&str; 1] = ["0befb523a9344a298c1a4dd80e3c00bf52cfd3326eee9fc3558fdbaad81d9105"];

/// The fusion's weights, if the graph computes `features` from `x3` in a
/// known form; `None` otherwise.
pub(crate) fn find(
    proto: &pb::ModelProto,
    model: &InferenceModel,
    x3: &str,
    features: &str,
) -> Option<FusionWeights> {
    let graph = proto.graph.as_ref()?;
    let region = backward_region(graph, features, &[x3])?;
    if !FORMS.contains(&hex(&fingerprint(graph, &region, is_weight)).as_str()) {
        return None;
    }
    let convs: Vec<PackedConv> = region
        .nodes
        .iter()
        .filter(|n| n.op_type == "Conv")
        .map(|n| conv3x3(n, model))
        .collect::<Option<_>>()?;
    let convs: [PackedConv; CONVS] = convs.try_into().ok()?;
    FusionWeights::new(convs, leaky_slope(&region)?)
}

/// The digest of the graph's part from `x3` to `features`, if there is
/// one: what [`FORMS`] must list for it to be taken.
#[cfg(test)]
pub(crate) fn region_digest(proto: &pb::ModelProto, x3: &str, features: &str) -> Option<String> {
    let graph = proto.graph.as_ref()?;
    let region = backward_region(graph, features, &[x3])?;
    Some(hex(&fingerprint(graph, &region, is_weight)))
}

/// A `Conv` node's weights and bias: only their shapes are fingerprinted.
fn is_weight(node: &pb::NodeProto, slot: usize) -> bool {
    node.op_type == "Conv" && slot > 0
}
