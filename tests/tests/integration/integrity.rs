//! Model integrity: the shipped checksums match the shipped files, a
//! corrupted copy is refused, and models whose inputs or outputs differ from
//! LiftFeat's (names, types, ranks, sizes, descriptor length) are refused
//! with an error that says what was expected.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use std::path::{Path, PathBuf};

use liftfeat::model::integrity::{digest_in_list, read_verified, sha256_hex, SUMS_FILE};
use liftfeat::{Error, Model, ModelConfig, DESCRIPTOR_DIM};
use prost::Message;
use tract_onnx::pb;

use crate::support::onnx::{ints, node, IR_VERSION, ONNX_FLOAT, ONNX_INT64, OPSET};

/// Side of the synthetic models in pixels, and their cell grid.
const SIDE: i64 = 32;
const CELLS: i64 = SIDE / 8;
/// Keypoint logit and normal channels of LiftFeat.
const LOGIT_CHANNELS: i64 = 65;
const NORMAL_CHANNELS: i64 = 3;

fn models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../runtime-std/models")
}

/// A fresh empty directory under the system temp dir.
fn temp_dir(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("liftfeat-integrity-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn sha256sums_lists_every_shipped_model_with_its_digest() {
    let dir = models_dir();
    let list = std::fs::read_to_string(dir.join(SUMS_FILE)).unwrap();
    let mut shipped = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_str().unwrap().to_string();
        if !(name.ends_with(".onnx") || name.ends_with(".pth")) {
            continue;
        }
        shipped += 1;
        let listed = digest_in_list(&list, &name)
            .unwrap()
            .unwrap_or_else(|| panic!("{name} is not in {SUMS_FILE}: regenerate it"));
        let actual = sha256_hex(&std::fs::read(&path).unwrap());
        assert_eq!(
            listed, actual,
            "{name} changed without {SUMS_FILE}: cd runtime-std/models && \
             sha256sum liftfeat.onnx liftfeat-int8.onnx liftfeat.pth > SHA256SUMS"
        );
    }
    assert!(
        shipped >= 3,
        "expected the fp32, int8 and PyTorch models, found {shipped}"
    );
}

#[test]
fn sha256_of_known_input() {
    // FIPS 180-2 example "abc".
    assert_eq!(
        sha256_hex(b"abc"),
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    );
}

#[test]
fn checksum_lines_are_parsed_strictly() {
    let hex = "ab".repeat(32);
    let list = format!("{hex}  a.onnx\n{hex} *b.onnx\n");
    assert_eq!(digest_in_list(&list, "a.onnx").unwrap(), Some(hex.clone()));
    assert_eq!(digest_in_list(&list, "b.onnx").unwrap(), Some(hex.clone()));
    assert_eq!(digest_in_list(&list, "c.onnx").unwrap(), None);
    let err = digest_in_list("xyz  a.onnx\n", "a.onnx").unwrap_err();
    assert!(err.contains("line 1"), "{err}");
}

#[test]
fn corrupted_copy_is_refused_and_a_good_copy_verifies() {
    let bytes = tiny_model(DESCRIPTOR_DIM as i64, TinyVariant::Plain);
    let dir = temp_dir("sums");
    let path = dir.join("model.onnx");
    std::fs::write(
        dir.join(SUMS_FILE),
        format!("{}  model.onnx\n", sha256_hex(&bytes)),
    )
    .unwrap();
    std::fs::write(&path, &bytes).unwrap();
    assert_eq!(read_verified(&path).unwrap(), bytes);
    Model::from_path(&path, ModelConfig::new(SIDE as usize, SIDE as usize)).unwrap();

    let mut corrupt = bytes.clone();
    let mid = corrupt.len() / 2;
    corrupt[mid] ^= 1;
    std::fs::write(&path, &corrupt).unwrap();
    let err = Model::from_path(&path, ModelConfig::new(SIDE as usize, SIDE as usize)).unwrap_err();
    let Error::ModelChecksum {
        expected,
        found,
        listed_in,
        ..
    } = &err
    else {
        panic!("{err}")
    };
    assert_eq!(*expected, sha256_hex(&bytes));
    assert_eq!(*found, sha256_hex(&corrupt));
    assert!(listed_in.ends_with(SUMS_FILE), "{err}");
    assert!(err.to_string().contains("corrupt"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sidecar_is_checked_first_and_must_hold_a_digest() {
    let bytes = tiny_model(DESCRIPTOR_DIM as i64, TinyVariant::Plain);
    let dir = temp_dir("sidecar");
    let path = dir.join("m.onnx");
    std::fs::write(&path, &bytes).unwrap();
    // The list is wrong, the sidecar right: the sidecar wins.
    std::fs::write(dir.join(SUMS_FILE), format!("{}  m.onnx\n", "0".repeat(64))).unwrap();
    std::fs::write(dir.join("m.onnx.sha256"), sha256_hex(&bytes)).unwrap();
    assert_eq!(read_verified(&path).unwrap(), bytes);
    // A wrong sidecar is a checksum error naming it.
    std::fs::write(
        dir.join("m.onnx.sha256"),
        format!("{}  m.onnx\n", "1".repeat(64)),
    )
    .unwrap();
    let err = read_verified(&path).unwrap_err();
    assert!(
        matches!(&err, Error::ModelChecksum { listed_in, .. } if listed_in.ends_with("m.onnx.sha256")),
        "{err}"
    );
    // A sidecar without a digest is a checksum-file error.
    std::fs::write(dir.join("m.onnx.sha256"), "not a digest").unwrap();
    let err = read_verified(&path).unwrap_err();
    assert!(matches!(err, Error::ModelChecksumFile { .. }), "{err}");
    // No sidecar, a malformed list: also a checksum-file error.
    std::fs::remove_file(dir.join("m.onnx.sha256")).unwrap();
    std::fs::write(dir.join(SUMS_FILE), "garbage\n").unwrap();
    let err = read_verified(&path).unwrap_err();
    assert!(matches!(err, Error::ModelChecksumFile { .. }), "{err}");
    // No checksum at all: the file loads unchecked.
    std::fs::remove_file(dir.join(SUMS_FILE)).unwrap();
    assert_eq!(read_verified(&path).unwrap(), bytes);
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---- models with unexpected inputs or outputs --------------------------------

fn value_info(name: &str, elem_type: i32, shape: &[i64]) -> pb::ValueInfoProto {
    use pb::tensor_shape_proto::{dimension::Value, Dimension};
    let dim = shape
        .iter()
        .map(|&d| Dimension {
            value: Some(Value::DimValue(d)),
            ..Default::default()
        })
        .collect();
    pb::ValueInfoProto {
        name: name.into(),
        r#type: Some(pb::TypeProto {
            value: Some(pb::type_proto::Value::TensorType(pb::type_proto::Tensor {
                elem_type,
                shape: Some(pb::TensorShapeProto { dim }),
            })),
            ..Default::default()
        }),
        ..Default::default()
    }
}

fn int_attr(name: &str, v: i64) -> pb::AttributeProto {
    pb::AttributeProto {
        name: name.into(),
        i: v,
        r#type: pb::attribute_proto::AttributeType::Int as i32,
        ..Default::default()
    }
}

fn repeats(name: &str, channels: i64) -> pb::TensorProto {
    pb::TensorProto {
        name: name.into(),
        dims: vec![4],
        data_type: ONNX_INT64,
        int64_data: vec![1, channels, 1, 1],
        ..Default::default()
    }
}

/// What is wrong with a [`tiny_model`].
#[derive(Clone, Copy, PartialEq)]
enum TinyVariant {
    /// Nothing: LiftFeat's names and shapes.
    Plain,
    /// The logits are cast to int64.
    IntegerLogits,
    /// A second graph input.
    TwoInputs,
    /// The input is declared int64.
    IntegerInput,
    /// The descriptor map has 16 x 16 cells instead of 4 x 4 (pooling by 2).
    WrongDescriptorGrid,
}

/// A `SIDE x SIDE` model with LiftFeat's input and output names whose
/// outputs tile the pooled input: `descriptor_dim` descriptor channels.
fn tiny_model(descriptor_dim: i64, variant: TinyVariant) -> Vec<u8> {
    let pool = |stride: i64| {
        vec![
            ints("kernel_shape", &[stride, stride]),
            ints("strides", &[stride, stride]),
        ]
    };
    let desc_pool = if variant == TinyVariant::WrongDescriptorGrid {
        2
    } else {
        8
    };
    let desc_cells = SIDE / desc_pool;
    let mut nodes = vec![
        node("AveragePool", &["image"], "pooled", pool(8)),
        node("AveragePool", &["image"], "dpooled", pool(desc_pool)),
        node("Tile", &["dpooled", "rd"], "descriptors", vec![]),
        node("Tile", &["image", "rn"], "normals", vec![]),
    ];
    let mut logits_type = ONNX_FLOAT;
    if variant == TinyVariant::IntegerLogits {
        nodes.push(node("Tile", &["pooled", "rk"], "k", vec![]));
        nodes.push(node(
            "Cast",
            &["k"],
            "logits",
            vec![int_attr("to", i64::from(ONNX_INT64))],
        ));
        logits_type = ONNX_INT64;
    } else {
        nodes.push(node("Tile", &["pooled", "rk"], "logits", vec![]));
    }
    let input_type = if variant == TinyVariant::IntegerInput {
        ONNX_INT64
    } else {
        ONNX_FLOAT
    };
    let mut input = vec![value_info("image", input_type, &[1, 1, SIDE, SIDE])];
    if variant == TinyVariant::TwoInputs {
        input.push(value_info("mask", ONNX_FLOAT, &[1, 1, SIDE, SIDE]));
    }
    let graph = pb::GraphProto {
        node: nodes,
        name: "tiny".into(),
        initializer: vec![
            repeats("rd", descriptor_dim),
            repeats("rk", LOGIT_CHANNELS),
            repeats("rn", NORMAL_CHANNELS),
        ],
        input,
        output: vec![
            value_info(
                "descriptors",
                ONNX_FLOAT,
                &[1, descriptor_dim, desc_cells, desc_cells],
            ),
            value_info("logits", logits_type, &[1, LOGIT_CHANNELS, CELLS, CELLS]),
            value_info("normals", ONNX_FLOAT, &[1, NORMAL_CHANNELS, SIDE, SIDE]),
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

fn load(bytes: &[u8]) -> liftfeat::Result<Model> {
    Model::from_bytes(bytes, ModelConfig::new(SIDE as usize, SIDE as usize))
}

/// The `what`, `expected` and `found` of a [`Error::ModelShape`].
fn shape_error(bytes: &[u8]) -> (String, String, String) {
    match load(bytes) {
        Err(Error::ModelShape {
            what,
            expected,
            found,
        }) => (what, expected, found),
        Err(e) => panic!("expected a model shape error, got {e}"),
        Ok(_) => panic!("the model loaded, an error was expected"),
    }
}

#[test]
fn the_tiny_model_itself_loads() {
    // The base of every refusal below is a valid LiftFeat-shaped model.
    load(&tiny_model(DESCRIPTOR_DIM as i64, TinyVariant::Plain)).unwrap();
}

#[test]
fn a_model_for_another_descriptor_size_is_refused() {
    for dim in [32, 128] {
        let (what, expected, found) = shape_error(&tiny_model(dim, TinyVariant::Plain));
        assert!(what.contains("descriptor size"), "{what}");
        assert!(
            expected.starts_with(&DESCRIPTOR_DIM.to_string()),
            "{expected}"
        );
        assert!(found.starts_with(&dim.to_string()), "{found}");
    }
}

#[test]
fn a_non_float_output_is_refused() {
    let (what, expected, _) = shape_error(&tiny_model(
        DESCRIPTOR_DIM as i64,
        TinyVariant::IntegerLogits,
    ));
    assert_eq!(what, "output `logits`");
    assert!(expected.contains("float [1, 65, 4, 4]"), "{expected}");
}

#[test]
fn a_second_input_is_refused() {
    let (what, expected, found) =
        shape_error(&tiny_model(DESCRIPTOR_DIM as i64, TinyVariant::TwoInputs));
    assert_eq!(what, "inputs");
    assert!(expected.contains("one input `image`"), "{expected}");
    assert!(found.contains('2'), "{found}");
}

#[test]
fn an_integer_input_is_refused() {
    let (what, expected, found) = shape_error(&tiny_model(
        DESCRIPTOR_DIM as i64,
        TinyVariant::IntegerInput,
    ));
    assert_eq!(what, "input `image`");
    assert!(expected.contains("f32 [1, 1, 32, 32]"), "{expected}");
    assert!(found.contains("I64"), "{found}");
}

#[test]
fn a_descriptor_map_of_the_wrong_grid_is_refused() {
    let (what, expected, _) = shape_error(&tiny_model(
        DESCRIPTOR_DIM as i64,
        TinyVariant::WrongDescriptorGrid,
    ));
    assert_eq!(what, "output `descriptors`");
    assert!(expected.contains("[1, 64, 4, 4]"), "{expected}");
}
