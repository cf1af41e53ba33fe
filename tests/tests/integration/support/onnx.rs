//! Builders of small in-memory ONNX graphs, shared by the model-error tests.

use tract_onnx::pb;

/// ONNX element type of f32.
pub const ONNX_FLOAT: i32 = 1;
/// ONNX element type of i64.
pub const ONNX_INT64: i32 = 7;
/// An opset every op the tests use exists in.
pub const OPSET: i64 = 13;
/// ONNX IR version written by current exporters.
pub const IR_VERSION: i64 = 8;

/// A node of type `op`, named after its single output.
pub fn node(
    op: &str,
    inputs: &[&str],
    output: &str,
    attribute: Vec<pb::AttributeProto>,
) -> pb::NodeProto {
    pb::NodeProto {
        input: inputs.iter().map(|s| (*s).into()).collect(),
        output: vec![output.into()],
        name: output.into(),
        op_type: op.into(),
        attribute,
        ..Default::default()
    }
}

/// An integer-list attribute.
pub fn ints(name: &str, v: &[i64]) -> pb::AttributeProto {
    pb::AttributeProto {
        name: name.into(),
        ints: v.to_vec(),
        r#type: pb::attribute_proto::AttributeType::Ints as i32,
        ..Default::default()
    }
}
