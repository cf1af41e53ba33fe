//! The tract model on the seeded fixture: loading, outputs against PyTorch,
//! and every model error.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use liftfeat::{Error, Model, ModelConfig};
use liftfeat_core::backend::Backend;
use liftfeat_tests::{data_dir, Fixture};
use prost::Message;
use tract_onnx::pb;

use crate::support::onnx::{ints, node, IR_VERSION, ONNX_FLOAT, ONNX_INT64, OPSET};

fn seeded_config(f: &Fixture) -> ModelConfig {
    let p = f.manifest.padded_size;
    ModelConfig::new(p.height, p.width)
}

fn value_info(name: &str, shape: &[i64]) -> pb::ValueInfoProto {
    use pb::tensor_shape_proto::{dimension::Value, Dimension};
    let dim = shape
        .iter()
        .map(|&d| Dimension {
            value: Some(Value::DimValue(d)),
            ..Default::default()
        })
        .collect();
    let tensor = pb::type_proto::Tensor {
        elem_type: ONNX_FLOAT,
        shape: Some(pb::TensorShapeProto { dim }),
    };
    pb::ValueInfoProto {
        name: name.into(),
        r#type: Some(pb::TypeProto {
            value: Some(pb::type_proto::Value::TensorType(tensor)),
            ..Default::default()
        }),
        ..Default::default()
    }
}

/// A graph with one input and outputs that are each `Identity(input)`.
fn identity_model(input: &str, input_shape: &[i64], outputs: &[&str]) -> Vec<u8> {
    let node = outputs
        .iter()
        .map(|o| pb::NodeProto {
            input: vec![input.into()],
            output: vec![(*o).into()],
            name: format!("id_{o}"),
            op_type: "Identity".into(),
            ..Default::default()
        })
        .collect();
    let graph = pb::GraphProto {
        node,
        name: "g".into(),
        input: vec![value_info(input, input_shape)],
        output: outputs.iter().map(|o| value_info(o, input_shape)).collect(),
        ..Default::default()
    };
    let model = pb::ModelProto {
        ir_version: IR_VERSION,
        opset_import: vec![pb::OperatorSetIdProto {
            domain: String::new(),
            version: OPSET,
        }],
        graph: Some(graph),
        ..Default::default()
    };
    model.encode_to_vec()
}

const NAMES: [&str; 3] = ["descriptors", "logits", "normals"];

#[test]
fn missing_model_file_is_a_read_error() {
    let err = Model::from_path("/nonexistent/liftfeat.onnx", ModelConfig::new(32, 32)).unwrap_err();
    assert!(matches!(err, Error::ModelRead { .. }), "{err}");
    assert!(
        err.to_string().contains("/nonexistent/liftfeat.onnx"),
        "{err}"
    );
}

#[test]
fn corrupt_model_bytes_are_invalid() {
    let f = Fixture::seeded();
    let mut bytes = std::fs::read(f.model_path()).unwrap();
    bytes.truncate(bytes.len() / 3);
    let err = Model::from_bytes(&bytes, seeded_config(&f)).unwrap_err();
    assert!(matches!(err, Error::ModelInvalid(_)), "{err}");
    let err = Model::from_bytes(b"not an onnx file", seeded_config(&f)).unwrap_err();
    assert!(matches!(err, Error::ModelInvalid(_)), "{err}");
}

#[test]
fn input_size_must_be_a_multiple_of_32() {
    let err = Model::from_bytes(&[], ModelConfig::new(120, 160)).unwrap_err();
    assert!(
        matches!(
            err,
            Error::InputSize {
                width: 160,
                height: 120,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn fixed_size_model_rejects_another_size() {
    let f = Fixture::seeded();
    let err = Model::from_path(f.model_path(), ModelConfig::new(256, 320)).unwrap_err();
    let Error::ModelShape {
        what,
        expected,
        found,
    } = &err
    else {
        panic!("{err}")
    };
    assert_eq!(what, "input `image`");
    assert!(expected.contains("256, 320"), "{err}");
    assert!(found.contains("128") && found.contains("160"), "{err}");
}

#[test]
fn wrong_output_shape_is_reported_with_the_expected_shape() {
    let bytes = identity_model("image", &[1, 1, 64, 64], &NAMES);
    let err = Model::from_bytes(&bytes, ModelConfig::new(64, 64)).unwrap_err();
    // The descriptor width is checked first: 1 channel instead of 64.
    let Error::ModelShape {
        what,
        expected,
        found,
    } = &err
    else {
        panic!("{err}")
    };
    assert!(what.contains("output `descriptors`"), "{err}");
    assert!(expected.contains("64"), "{err}");
    assert!(found.contains("[1, 1, 64, 64]"), "{err}");
}

/// `identity_model` decoded, changed by `edit` and encoded again.
fn edited_model(edit: impl FnOnce(&mut pb::GraphProto)) -> Vec<u8> {
    let bytes = identity_model("image", &[1, 1, 64, 64], &NAMES);
    let mut model = pb::ModelProto::decode(bytes.as_slice()).unwrap();
    edit(model.graph.as_mut().unwrap());
    model.encode_to_vec()
}

fn invalid_message(bytes: &[u8]) -> String {
    match Model::from_bytes(bytes, ModelConfig::new(64, 64)) {
        Err(Error::ModelInvalid(why)) => why,
        other => panic!("expected ModelInvalid, got {:?}", other.err()),
    }
}

/// Fuzz finding (`model_load`, 2026-12-12): tract 0.23 panicked ("no entry
/// found for key") on a graph output that nothing produces. The input the
/// fuzzer found is kept in `tests/data/fuzz/`.
#[test]
fn graph_output_produced_by_nothing_is_invalid_not_a_panic() {
    let found = std::fs::read(data_dir().join("fuzz/model_load_unknown_output.bin")).unwrap();
    assert!(Model::from_bytes(&found, ModelConfig::new(32, 32)).is_err());
    let bytes = edited_model(|g| g.output.push(value_info("nowhere", &[1, 1, 64, 64])));
    let why = invalid_message(&bytes);
    assert!(why.contains("`nowhere`"), "{why}");
    let bytes = edited_model(|g| g.output[0].name.clear());
    assert!(invalid_message(&bytes).contains("graph output ``"));
}

/// Fuzz finding (`model_load`, 2026-12-12): tract 0.23 panicked (index out
/// of bounds in its padding computation) on a Conv with 3 `pads` values.
#[test]
fn conv_and_pool_geometry_must_be_two_dimensional() {
    let found = std::fs::read(data_dir().join("fuzz/model_load_conv_pads.bin")).unwrap();
    let why = match Model::from_bytes(&found, ModelConfig::new(32, 32)) {
        Err(Error::ModelInvalid(why)) => why,
        other => panic!("expected ModelInvalid, got {:?}", other.err()),
    };
    assert!(why.contains("`pads` has 3 values, expected 4"), "{why}");
    let bytes = edited_model(|g| {
        g.node[0].op_type = "MaxPool".into();
        g.node[0].attribute.push(ints("kernel_shape", &[2, 2, 2]));
    });
    assert!(invalid_message(&bytes).contains("`kernel_shape` has 3 values, expected 2"));
}

#[test]
fn subgraphs_and_missing_graphs_are_refused() {
    let bytes = edited_model(|g| {
        let body = g.clone();
        g.node[0].attribute.push(pb::AttributeProto {
            name: "then_branch".into(),
            g: Some(body),
            r#type: pb::attribute_proto::AttributeType::Graph as i32,
            ..Default::default()
        });
    });
    assert!(invalid_message(&bytes).contains("subgraph"));
    let empty = pb::ModelProto {
        ir_version: IR_VERSION,
        ..Default::default()
    };
    assert!(invalid_message(&empty.encode_to_vec()).contains("no graph"));
}

#[test]
fn missing_output_is_reported_with_the_names_found() {
    let bytes = identity_model(
        "image",
        &[1, 1, 64, 64],
        &["descriptors", "scores", "normals"],
    );
    let err = Model::from_bytes(&bytes, ModelConfig::new(64, 64)).unwrap_err();
    assert!(
        matches!(&err, Error::ModelShape { what, found, .. } if what == "outputs" && found.contains("scores")),
        "{err}"
    );
}

#[test]
fn wrong_input_name_or_rank_is_rejected() {
    let bytes = identity_model("x", &[1, 1, 64, 64], &NAMES);
    let err = Model::from_bytes(&bytes, ModelConfig::new(64, 64)).unwrap_err();
    assert!(
        matches!(&err, Error::ModelShape { what, .. } if what == "input name"),
        "{err}"
    );
    let bytes = identity_model("image", &[1, 64, 64], &NAMES);
    let err = Model::from_bytes(&bytes, ModelConfig::new(64, 64)).unwrap_err();
    assert!(
        matches!(&err, Error::ModelShape { what, .. } if what == "input `image`"),
        "{err}"
    );
    let bytes = identity_model("image", &[1, 3, 64, 64], &NAMES);
    let err = Model::from_bytes(&bytes, ModelConfig::new(64, 64)).unwrap_err();
    assert!(
        matches!(&err, Error::ModelShape { what, .. } if what == "input `image`"),
        "{err}"
    );
}

/// Side of the synthetic models in pixels (an 8 x 8 cell grid).
const SYNTH_SIDE: i64 = 64;

fn int64_tensor(name: &str, v: &[i64]) -> pb::TensorProto {
    pb::TensorProto {
        name: name.into(),
        dims: vec![v.len() as i64],
        data_type: ONNX_INT64,
        int64_data: v.to_vec(),
        ..Default::default()
    }
}

/// A model with LiftFeat's input and output shapes whose outputs are
/// `t / t` for tiles `t` of the (pooled) input: finite for a positive
/// image, NaN for a black one.
fn ratio_model() -> Vec<u8> {
    let s = SYNTH_SIDE;
    let c = s / 8;
    let nodes = vec![
        node(
            "AveragePool",
            &["image"],
            "pooled",
            vec![ints("kernel_shape", &[8, 8]), ints("strides", &[8, 8])],
        ),
        node("Tile", &["pooled", "r64"], "d", vec![]),
        node("Div", &["d", "d"], "descriptors", vec![]),
        node("Tile", &["pooled", "r65"], "k", vec![]),
        node("Div", &["k", "k"], "logits", vec![]),
        node("Tile", &["image", "r3"], "n", vec![]),
        node("Div", &["n", "n"], "normals", vec![]),
    ];
    let graph = pb::GraphProto {
        node: nodes,
        name: "ratio".into(),
        initializer: vec![
            int64_tensor("r64", &[1, 64, 1, 1]),
            int64_tensor("r65", &[1, 65, 1, 1]),
            int64_tensor("r3", &[1, 3, 1, 1]),
        ],
        input: vec![value_info("image", &[1, 1, s, s])],
        output: vec![
            value_info("descriptors", &[1, 64, c, c]),
            value_info("logits", &[1, 65, c, c]),
            value_info("normals", &[1, 3, s, s]),
        ],
        ..Default::default()
    };
    pb::ModelProto {
        ir_version: IR_VERSION,
        opset_import: vec![pb::OperatorSetIdProto {
            domain: String::new(),
            version: OPSET,
        }],
        graph: Some(graph),
        ..Default::default()
    }
    .encode_to_vec()
}

fn infer_err(model: &mut Model, input: &[f32]) -> Error {
    match model.infer(input) {
        Ok(_) => panic!("inference succeeded, an error was expected"),
        Err(e) => e,
    }
}

#[test]
fn nan_in_the_network_output_is_an_error() {
    let side = SYNTH_SIDE as usize;
    let mut model = Model::from_bytes(&ratio_model(), ModelConfig::new(side, side)).unwrap();
    let ones = vec![1.0; side * side];
    let out = model.infer(&ones).unwrap();
    assert!(out.descriptors.as_slice().iter().all(|&v| v == 1.0));
    let err = infer_err(&mut model, &vec![0.0; side * side]);
    assert!(
        matches!(
            err,
            Error::NonFiniteOutput {
                output: "descriptors",
                index: 0,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("NaN"), "{err}");
}

#[test]
fn wrong_input_length_is_an_error() {
    let side = SYNTH_SIDE as usize;
    let mut model = Model::from_bytes(&ratio_model(), ModelConfig::new(side, side)).unwrap();
    let err = infer_err(&mut model, &vec![1.0; side * side - 1]);
    assert!(
        matches!(
            err,
            Error::InputLength {
                expected: 4096,
                actual: 4095
            }
        ),
        "{err}"
    );
}
