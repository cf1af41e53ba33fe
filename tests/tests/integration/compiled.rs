//! Compiled models (`Model::compile`): the same outputs as the ONNX they
//! come from, and a clear error for every way the file can be wrong.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use liftfeat::model::integrity::sha256_hex;
use liftfeat::{Error, Model, ModelConfig};
use liftfeat_tests::Fixture;

use crate::support::outputs::all_outputs;

fn seeded_config(f: &Fixture) -> ModelConfig {
    let p = f.manifest.padded_size;
    ModelConfig::new(p.height, p.width)
}

fn compiled_seeded(f: &Fixture) -> Vec<u8> {
    let onnx = std::fs::read(f.model_path()).unwrap();
    Model::compile(&onnx, seeded_config(f)).unwrap()
}

/// Index where the header's empty line ends (the payload starts).
fn payload_start(bytes: &[u8]) -> usize {
    bytes.windows(2).position(|w| w == b"\n\n").unwrap() + 2
}

/// `bytes` with header line `key ...` (after the first line) replaced by
/// `key value`.
fn with_header_field(bytes: &[u8], key: &str, value: &str) -> Vec<u8> {
    let start = payload_start(bytes);
    let header = std::str::from_utf8(&bytes[..start - 2]).unwrap();
    let mut lines = header.lines();
    let mut edited = format!("{}\n", lines.next().unwrap());
    for l in lines {
        match l.split_once(' ') {
            Some((k, _)) if k == key => edited.push_str(&format!("{key} {value}\n")),
            _ => edited.push_str(&format!("{l}\n")),
        }
    }
    let mut out = edited.into_bytes();
    out.extend_from_slice(&bytes[start - 1..]);
    out
}

fn invalid_message(bytes: &[u8], config: ModelConfig) -> String {
    match Model::from_bytes(bytes, config) {
        Err(Error::ModelInvalid(why)) => why,
        other => panic!("expected ModelInvalid, got {:?}", other.err()),
    }
}

/// The compiled model and its ONNX, with the native stem or tract alone,
/// give bit-identical outputs.
fn same_outputs_as_the_onnx(native: bool) {
    let f = Fixture::seeded();
    let config = seeded_config(&f).with_native_stem(native);
    let onnx = std::fs::read(f.model_path()).unwrap();
    let compiled = Model::compile(&onnx, config).unwrap();
    let mut from_onnx = Model::from_path(f.model_path(), config).unwrap();
    let mut from_compiled = Model::from_bytes(&compiled, config).unwrap();
    assert_eq!(from_compiled.native_stem(), native);
    assert_eq!(from_onnx.native_stem(), from_compiled.native_stem());
    for side in ["left", "right"] {
        let input = f.f32(&format!("{side}/input")).data;
        let a = all_outputs(&mut from_onnx, &input);
        let b = all_outputs(&mut from_compiled, &input);
        assert_eq!(a.len(), b.len());
        let differing = a.iter().zip(&b).filter(|(x, y)| x != y).count();
        assert_eq!(differing, 0, "{side}: {differing} values differ");
    }
}

#[test]
fn compiled_model_gives_the_onnx_outputs_exactly() {
    same_outputs_as_the_onnx(true);
}

#[test]
fn compiled_model_without_the_native_stem_gives_the_onnx_outputs_exactly() {
    same_outputs_as_the_onnx(false);
}

#[test]
fn sections_of_the_wrong_length_are_refused() {
    let f = Fixture::seeded();
    let compiled = compiled_seeded(&f);
    // (section, its error, a length field set too long, and its error)
    let cases = [
        ("stem", "stem section has the wrong length", "stem"),
        ("head", "no normal head's", "graph"),
    ];
    for (section, wrong, field) in cases {
        let len = header_number(&compiled, section);
        assert!(len > 0, "the seeded model compiles with its {section}");
        let short = with_header_field(&compiled, section, &(len - 4).to_string());
        let why = invalid_message(&short, seeded_config(&f));
        assert!(why.contains(wrong), "{section}: {why}");
        let long = with_header_field(&compiled, field, &usize::MAX.to_string());
        let why = invalid_message(&long, seeded_config(&f));
        assert!(why.contains("longer than the file"), "{field}: {why}");
    }
}

#[test]
fn compiled_model_loads_from_a_file() {
    let f = Fixture::seeded();
    let path = std::env::temp_dir().join(format!("liftfeat-compiled-{}.lfc", std::process::id()));
    std::fs::write(&path, compiled_seeded(&f)).unwrap();
    let model = Model::from_path(&path, seeded_config(&f));
    std::fs::remove_file(&path).unwrap();
    assert_eq!(model.unwrap().config().input, seeded_config(&f).input);
}

#[test]
fn compiled_model_refuses_another_input_size() {
    let f = Fixture::seeded();
    let compiled = compiled_seeded(&f);
    let p = f.manifest.padded_size;
    let other = ModelConfig::new(p.height + 32, p.width);
    let err = Model::from_bytes(&compiled, other).unwrap_err();
    let Error::ModelShape { what, found, .. } = &err else {
        panic!("{err}")
    };
    assert!(what.contains("compiled model"), "{err}");
    assert!(
        found.contains(&format!("{}x{}", p.width, p.height)),
        "{err}"
    );
}

#[test]
fn changed_payload_fails_its_digest() {
    let f = Fixture::seeded();
    let mut compiled = compiled_seeded(&f);
    let at = payload_start(&compiled) + (compiled.len() - payload_start(&compiled)) / 2;
    compiled[at] ^= 1;
    let err = Model::from_bytes(&compiled, seeded_config(&f)).unwrap_err();
    assert!(matches!(err, Error::ModelChecksum { .. }), "{err}");
    let mut truncated = compiled_seeded(&f);
    truncated.truncate(truncated.len() - 1);
    let err = Model::from_bytes(&truncated, seeded_config(&f)).unwrap_err();
    assert!(matches!(err, Error::ModelChecksum { .. }), "{err}");
}

/// The number on header line `key ...`: a section's byte length.
fn header_number(compiled: &[u8], key: &str) -> usize {
    let header = std::str::from_utf8(&compiled[..payload_start(compiled)]).unwrap();
    let prefix = format!("{key} ");
    header
        .lines()
        .find_map(|l| l.strip_prefix(&prefix))
        .unwrap()
        .parse()
        .unwrap()
}

/// The byte length of the stem section.
fn stem_len(compiled: &[u8]) -> usize {
    header_number(compiled, "stem")
}

/// The byte length of the head section.
fn head_len(compiled: &[u8]) -> usize {
    header_number(compiled, "head")
}

#[test]
fn garbage_payload_with_a_matching_digest_is_invalid() {
    let f = Fixture::seeded();
    let compiled = compiled_seeded(&f);
    let start = payload_start(&compiled);
    // The stem and head sections stay; the graphs after them are garbage
    // of the same length.
    let sections = stem_len(&compiled) + head_len(&compiled);
    let mut payload = compiled[start..start + sections].to_vec();
    let garbage = b"not a tar archive at all".iter().copied().cycle();
    payload.extend(garbage.take(compiled.len() - start - sections));
    let why = invalid_message(&with_payload(&compiled, &payload), seeded_config(&f));
    assert!(
        why.contains("compiled model: cannot read its graph"),
        "{why}"
    );
}

/// The version on the header's `tract` line.
fn header_tract(compiled: &[u8]) -> String {
    let header = std::str::from_utf8(&compiled[..payload_start(compiled)]).unwrap();
    header
        .lines()
        .find_map(|l| l.strip_prefix("tract "))
        .unwrap_or_else(|| panic!("no tract line in {header}"))
        .to_string()
}

/// How tract records the version `v` that wrote an NNEF graph.
fn tract_record(v: &str) -> String {
    format!("\"tract_nnef_ser_version\", \"{v}\"")
}

/// Bytes of the two zero blocks that end a tar archive.
const TAR_END_MARKER: usize = 1024;

/// `compiled` with its payload replaced by `payload`, the digest updated.
fn with_payload(compiled: &[u8], payload: &[u8]) -> Vec<u8> {
    let mut bytes = compiled[..payload_start(compiled)].to_vec();
    bytes.extend_from_slice(payload);
    with_header_field(&bytes, "sha256", &sha256_hex(payload))
}

#[test]
fn cut_graph_with_a_matching_digest_is_invalid() {
    let f = Fixture::seeded();
    let compiled = compiled_seeded(&f);
    let payload = &compiled[payload_start(&compiled)..];
    // The last 1024 bytes are the tar's end marker: cuts reach into the entries.
    let end = payload.len() - TAR_END_MARKER;
    for cut in [0, 1, 511, 512, 1536, payload.len() / 3, end - 1, end - 1024] {
        let why = invalid_message(&with_payload(&compiled, &payload[..cut]), seeded_config(&f));
        assert!(why.starts_with("compiled model"), "cut at {cut}: {why}");
    }
}

#[test]
fn graph_written_by_another_tract_is_refused_even_under_a_matching_header() {
    let f = Fixture::seeded();
    let compiled = compiled_seeded(&f);
    let tract = header_tract(&compiled);
    // Same length, so the tar entry stays well formed.
    let other = format!("9{}", &tract[1..]);
    let (ours, theirs) = (tract_record(&tract), tract_record(&other));
    let payload = &compiled[payload_start(&compiled)..];
    let at = payload
        .windows(ours.len())
        .position(|w| w == ours.as_bytes())
        .unwrap();
    let mut edited = payload.to_vec();
    edited[at..at + ours.len()].copy_from_slice(theirs.as_bytes());
    let why = invalid_message(&with_payload(&compiled, &edited), seeded_config(&f));
    assert!(
        why.contains(&format!("written with tract {other}")) && why.contains("liftfeat compile"),
        "{why}"
    );
}

#[test]
fn another_version_or_format_is_refused_with_the_fix() {
    let f = Fixture::seeded();
    let compiled = compiled_seeded(&f);
    let why = invalid_message(
        &with_header_field(&compiled, "liftfeat", "0.0.1"),
        seeded_config(&f),
    );
    assert!(
        why.contains("0.0.1") && why.contains("liftfeat compile"),
        "{why}"
    );
    let why = invalid_message(
        &with_header_field(&compiled, "format", "1"),
        seeded_config(&f),
    );
    assert!(why.contains("format 1"), "{why}");
    let why = invalid_message(
        &with_header_field(&compiled, "tract", "0.0.1"),
        seeded_config(&f),
    );
    assert!(
        why.contains("tract 0.0.1") && why.contains("liftfeat compile"),
        "{why}"
    );
    let why = invalid_message(
        &with_header_field(&compiled, "height", "x"),
        seeded_config(&f),
    );
    assert!(why.contains("bad height"), "{why}");
}

#[test]
fn header_names_the_tract_that_wrote_the_graph() {
    let f = Fixture::seeded();
    let compiled = compiled_seeded(&f);
    let tract = header_tract(&compiled);
    // The version tract itself writes into the NNEF graph it stores.
    let recorded = tract_record(&tract);
    let payload = String::from_utf8_lossy(&compiled[payload_start(&compiled)..]);
    assert!(
        payload.contains(&recorded),
        "{tract} not recorded in the graph"
    );
}

#[test]
fn header_without_an_end_is_refused() {
    let f = Fixture::seeded();
    let mut bytes = b"liftfeat compiled model\n".to_vec();
    bytes.extend(std::iter::repeat_n(b'a', 4096));
    let why = invalid_message(&bytes, seeded_config(&f));
    assert!(why.contains("no header end"), "{why}");
    let why = invalid_message(b"liftfeat compiled model", seeded_config(&f));
    assert!(why.contains("no header end"), "{why}");
}

#[test]
fn compiling_a_broken_onnx_is_the_load_error() {
    let f = Fixture::seeded();
    let err = Model::compile(b"not an onnx file", seeded_config(&f)).unwrap_err();
    assert!(matches!(err, Error::ModelInvalid(_)), "{err}");
    let compiled = compiled_seeded(&f);
    let err = Model::compile(&compiled, seeded_config(&f)).unwrap_err();
    assert!(err.to_string().contains("compiled already"), "{err}");
    let err = Model::compile(&[], ModelConfig::new(120, 160)).unwrap_err();
    assert!(matches!(err, Error::InputSize { .. }), "{err}");
}
