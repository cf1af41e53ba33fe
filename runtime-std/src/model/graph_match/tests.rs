//! Recognition of the stem and the normal head in the seeded parity
//! fixture and the default model, and refusal of changed graphs.

use liftfeat_core::view::GridSize;

use super::fusion;
use super::lifting;
use super::normal_head::{self, Form};
use super::stem;
use crate::model::load;
use crate::native::conv3x3::Activation;

/// LiftFeat's LeakyReLU slope.
const SLOPE: f32 = 0.1;

/// The seeded parity fixture's graph and tract's model of it.
fn seeded() -> (
    tract_onnx::pb::ModelProto,
    tract_onnx::prelude::InferenceModel,
) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/data/parity/seeded/liftfeat_seeded_128x160.onnx"
    );
    let bytes = std::fs::read(path).expect("the seeded fixture");
    load::parse(&bytes).expect("parses")
}

/// `proto` with `tensor` added as a graph output.
fn with_output(proto: &tract_onnx::pb::ModelProto, tensor: &str) -> tract_onnx::pb::ModelProto {
    let mut out = proto.clone();
    let graph = out.graph.as_mut().expect("graph");
    graph.output.push(tract_onnx::pb::ValueInfoProto {
        name: tensor.into(),
        ..Default::default()
    });
    out
}

#[test]
fn the_third_stage_is_taken_where_nothing_else_reads_into_it() {
    let (proto, model) = seeded();
    let stages = |p: &tract_onnx::pb::ModelProto| stem::find(p, &model).map(|(w, _)| w.stages());
    assert_eq!(stages(&proto), Some(3));
    // conv3a's ReLU, or the third stage's output, read as a graph output:
    // the stem stops after two stages.
    for tensor in ["/Relu_4_output_0", "/MaxPool_2_output_0"] {
        assert_eq!(stages(&with_output(&proto, tensor)), Some(2), "{tensor}");
    }
    // The second stage's output read elsewhere: no stem at all.
    assert_eq!(stages(&with_output(&proto, "/MaxPool_1_output_0")), None);
    let (weights, _) = stem::find(&proto, &model).expect("stem");
    let shape = weights.output_shape(GridSize::new(128, 160));
    assert_eq!(shape, [1, 64, 16, 20]);
}

/// The default model's ONNX graph.
fn default_model() -> Vec<u8> {
    read(DEFAULT_MODEL)
}

/// The default model, in the direct form.
const DEFAULT_MODEL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/models/liftfeat.onnx");
/// The seeded parity fixture, in PyTorch's plain form.
const SEEDED_MODEL: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../tests/data/parity/seeded/liftfeat_seeded_128x160.onnx"
);

fn read(path: &str) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

#[test]
fn the_exported_forms_are_recognised() {
    for (path, form) in [(DEFAULT_MODEL, Form::Direct), (SEEDED_MODEL, Form::Plain)] {
        let (proto, model) = load::parse(&read(path)).expect("parses");
        let digest = normal_head::region_digest(&proto).expect("a head region");
        assert_eq!(
            normal_head::form_of(&digest),
            Some(form),
            "{path}: digest {digest}"
        );
        let (weights, _) = normal_head::find(&proto, &model).expect("found");
        let inputs: Vec<usize> = weights.layers.iter().map(|l| l.inputs).collect();
        let outputs: Vec<usize> = weights.layers.iter().map(|l| l.outputs).collect();
        assert_eq!(inputs, [64, 96, 32, 48, 16, 24]);
        assert_eq!(outputs, [32, 32, 16, 16, 8, 3]);
        assert_eq!(weights.act, Activation::leaky(SLOPE).expect("slope"));
        assert_eq!(weights.epsilon, 1e-12);
    }
}

#[test]
fn a_changed_head_is_not_taken_for_the_exported_one() {
    let (proto, model) = load::parse(&default_model()).expect("parses");
    let graph_of = |p: &tract_onnx::pb::ModelProto| p.graph.clone().expect("graph");
    // A different slope, an upsampling weight, a renamed scope.
    let mut slope = proto.clone();
    let mut g = graph_of(&slope);
    let relu = g
        .node
        .iter_mut()
        .find(|n| n.name == "/depth_head/LeakyRelu_1")
        .expect("relu");
    relu.attribute[0].f = 0.2;
    slope.graph = Some(g);
    let mut blend = proto.clone();
    let mut g = graph_of(&blend);
    let mul = g
        .node
        .iter_mut()
        .find(|n| n.name == "/depth_head/Constant_17")
        .expect("constant");
    let t = mul.attribute[0].t.as_mut().expect("tensor");
    t.raw_data = 0.3f32.to_le_bytes().to_vec();
    blend.graph = Some(g);
    let mut scope = proto.clone();
    let mut g = graph_of(&scope);
    for n in &mut g.node {
        n.name = n.name.replace("/depth_head/", "/head/");
    }
    scope.graph = Some(g);
    for (what, p) in [("slope", slope), ("blend", blend), ("scope", scope)] {
        assert!(normal_head::find(&p, &model).is_none(), "{what}");
    }
}

/// The tensor the lifting reads the raw descriptors from, in both models.
const RAW_DESCRIPTORS: &str = "/descriptor_head/layer/layer.3/layer/layer.0/Conv_output_0";

#[test]
fn the_exported_lifting_is_recognised() {
    let (proto, model) = load::parse(&default_model()).expect("parses");
    let digest = lifting::region_digest(&proto, RAW_DESCRIPTORS).expect("a lifting region");
    let weights = lifting::find(&proto, &model, RAW_DESCRIPTORS);
    let weights = weights.unwrap_or_else(|| panic!("digest {digest}"));
    assert_eq!(weights.dim(), 64);
    assert_eq!(weights.normal_values(), 192);
    assert_eq!(weights.layers.len(), 3);
    assert_eq!(weights.widest_hidden(), 128);
    assert_eq!(weights.epsilon, 1e-12);
    // PyTorch's own export fixes the input size in its reshapes and uses
    // Softmax: another form, left to tract.
    let (proto, model) = load::parse(&read(SEEDED_MODEL)).expect("parses");
    assert!(lifting::region_digest(&proto, RAW_DESCRIPTORS).is_some());
    assert!(lifting::find(&proto, &model, RAW_DESCRIPTORS).is_none());
}

#[test]
fn a_changed_lifting_is_not_taken_for_the_exported_one() {
    let (proto, model) = load::parse(&default_model()).expect("parses");
    let graph_of = |p: &tract_onnx::pb::ModelProto| p.graph.clone().expect("graph");
    // A ReLU turned into a sigmoid; the softmax's max turned into a mean.
    let mut act = proto.clone();
    let mut g = graph_of(&act);
    let relu = g
        .node
        .iter_mut()
        .find(|n| n.name == "/feature_boost/denc/encoder/encoder.1/Relu")
        .expect("relu");
    relu.op_type = "Sigmoid".into();
    act.graph = Some(g);
    let mut reduce = proto.clone();
    let mut g = graph_of(&reduce);
    let max = g
        .node
        .iter_mut()
        .find(|n| n.name == "/feature_boost/attn_proj/layers.1/attn/ReduceMax")
        .expect("reduce max");
    max.op_type = "ReduceMean".into();
    reduce.graph = Some(g);
    for (what, p) in [("activation", act), ("reduction", reduce)] {
        assert!(
            lifting::find(&p, &model, RAW_DESCRIPTORS).is_none(),
            "{what}"
        );
    }
    // Read from an earlier tensor: the region then holds the descriptor
    // head too, which is no lifting.
    assert!(lifting::find(&proto, &model, "/conv_fusion34/Conv_output_0").is_none());
}

/// Stage 3's output and the fused 1/8 map, in the exported graphs.
const STAGE3: &str = "/MaxPool_2_output_0";
const FUSED: &str = "/conv_fusion34/Conv_output_0";

#[test]
fn the_exported_fusion_is_recognised() {
    let (proto, model) = load::parse(&default_model()).expect("parses");
    let digest = fusion::region_digest(&proto, STAGE3, FUSED).expect("a fusion region");
    let weights = fusion::find(&proto, &model, STAGE3, FUSED);
    let weights = weights.unwrap_or_else(|| panic!("digest {digest}"));
    assert_eq!(weights.input_channels(), 64);
    assert_eq!(weights.output_channels(), 64);
    assert_eq!(weights.act, Activation::leaky(SLOPE).expect("slope"));
    // PyTorch's own export upsamples with Resize: another form.
    let (proto, model) = load::parse(&read(SEEDED_MODEL)).expect("parses");
    assert!(fusion::find(&proto, &model, STAGE3, FUSED).is_none());
    // From another tensor the region is another one.
    let (proto, model) = load::parse(&default_model()).expect("parses");
    assert!(fusion::find(&proto, &model, "/MaxPool_3_output_0", FUSED).is_none());
}
