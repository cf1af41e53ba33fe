//! The network outputs of one inference as one flat list.
// Helpers fail the calling test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use std::path::Path;

use liftfeat::Model;
use liftfeat_core::backend::Backend;
use liftfeat_core::view::Logits;
use prost::Message;
use tract_onnx::pb;

/// Every output value of one inference, in a fixed order: descriptors,
/// logits, then the three normal channels.
pub fn all_outputs(model: &mut Model, input: &[f32]) -> Vec<f32> {
    let out = model.infer(input).unwrap();
    let Logits::F32(logits) = out.logits else {
        panic!("f32 logits expected")
    };
    let mut all = out.descriptors.as_slice().to_vec();
    all.extend_from_slice(logits.as_slice());
    for c in 0..3 {
        all.extend_from_slice(out.normals.channel(c));
    }
    all
}

/// The ONNX model at `path` with `tensor` added as a graph output.
pub fn with_output(path: &Path, tensor: &str) -> Vec<u8> {
    let bytes = std::fs::read(path).unwrap();
    let mut model = pb::ModelProto::decode(bytes.as_slice()).unwrap();
    let graph = model.graph.as_mut().unwrap();
    assert!(
        graph
            .node
            .iter()
            .any(|n| n.output.iter().any(|o| o == tensor)),
        "{tensor} is not in the graph"
    );
    graph.output.push(pb::ValueInfoProto {
        name: tensor.into(),
        ..Default::default()
    });
    model.encode_to_vec()
}
