//! Compiled models: the graph for one input size, already typed and
//! decluttered by tract and stored as NNEF, so that loading it is reading
//! plus tract's code generation only (faster than ONNX where tract types
//! the whole graph; BENCHMARKS.md, "Compiled models").
//!
//! File layout: the line [`MAGIC`], then `key value` lines (the format
//! version, the liftfeat and tract versions that wrote it, the input height
//! and width, the byte lengths of the stem section, the head section and
//! the first graph, and the SHA-256 of the payload), an empty line, and the
//! payload: the stem section, the head section, then tract's NNEF tar of
//! the graph, or of the two graphs around the normal head. When the graph
//! starts with LiftFeat's float stem and `native_stem` is on, the stem's
//! weights are the stem section (`stem::to_bytes`) and the graph starts
//! after them; when it has the exported normal head and `native_normals`
//! is on, the head's weights are the head section
//! (`normal_head::to_bytes`), and the first graph ends at the head's input
//! and the second starts from it and the normals. Such a file always runs
//! these parts natively, with the plain-Rust kernel on CPUs without a SIMD
//! one. A file is refused when it was
//! written by another liftfeat or tract version (tract's NNEF extensions are
//! not a stable format, and a library user's lockfile may pick another tract
//! patch release), for another input size, or when its payload does not
//! match its digest.

use std::io::Cursor;
use std::sync::{Arc, OnceLock};
use std::time::Instant;

use tract_nnef::framework::Nnef;
use tract_onnx::prelude::{Framework, InferenceModelExt, TypedModel};
use tract_onnx::WithOnnx;

use super::graph_match;
use super::integrity::sha256_hex;
use super::load::{
    check_head_input, check_named_outputs, check_outputs, cut_stem, parse, pin_input, runnable,
    shape_err, typed_checked, unwind_to_error, with_head, AfterHead, Front, Loaded,
};
use super::{ModelConfig, DESCRIPTORS_NAME, LOGITS_NAME};
use crate::error::{Error, Result};
use crate::native::normal_head::{self, NormalHead};
use crate::native::stem::{self, Stem};

/// First line of every compiled model.
pub const MAGIC: &str = "liftfeat compiled model";
/// Version of this layout.
const FORMAT_VERSION: &str = "4";
/// The liftfeat version that writes and reads compiled models.
const PRODUCER: &str = env!("CARGO_PKG_VERSION");
/// Most header bytes read before the empty line.
const MAX_HEADER: usize = 1024;
/// Header keys, in the order written.
const KEY_FORMAT: &str = "format";
const KEY_PRODUCER: &str = "liftfeat";
const KEY_TRACT: &str = "tract";
const KEY_HEIGHT: &str = "height";
const KEY_WIDTH: &str = "width";
const KEY_STEM: &str = "stem";
const KEY_HEAD: &str = "head";
const KEY_GRAPH: &str = "graph";
const KEY_DIGEST: &str = "sha256";

/// NNEF graph property in which tract records the version that wrote it.
const TRACT_VERSION_PROPERTY: &str = "tract_nnef_ser_version";

/// The NNEF framework with the ONNX operators this runtime's graphs use.
fn framework() -> Nnef {
    tract_nnef::nnef().with_onnx()
}

/// The version of the tract NNEF serializer linked into this build: the
/// version it records in an empty graph it writes and reads back. Read once
/// per process (it is whatever the final binary's lockfile chose).
fn linked_tract(nnef: &Nnef) -> Result<&'static str> {
    static VERSION: OnceLock<String> = OnceLock::new();
    if let Some(v) = VERSION.get() {
        return Ok(v);
    }
    let tar = nnef
        .write_to_tar(&TypedModel::default(), Vec::new())
        .map_err(|e| refused(format!("tract cannot write an empty graph: {e:#}")))?;
    let empty = nnef
        .model_for_read(&mut Cursor::new(tar))
        .map_err(|e| refused(format!("tract cannot read an empty graph: {e:#}")))?;
    let version = recorded_tract(&empty)
        .ok_or_else(|| refused("tract records no version in the graphs it writes"))?;
    Ok(VERSION.get_or_init(|| version))
}

/// The tract version recorded in a graph read from NNEF, if any.
fn recorded_tract(model: &TypedModel) -> Option<String> {
    model
        .properties
        .get(TRACT_VERSION_PROPERTY)
        .and_then(|t| t.as_plain_ram()?.to_scalar::<String>().ok().cloned())
}

/// Whether `bytes` start like a compiled model.
pub(super) fn is_compiled(bytes: &[u8]) -> bool {
    bytes.starts_with(MAGIC.as_bytes())
}

/// Compiles an ONNX graph for the input size of `config` (its threads do
/// not matter): checked, typed and decluttered as [`super::Model::from_bytes`]
/// does, then written as a compiled model.
pub(super) fn compile(onnx: &[u8], config: &ModelConfig) -> Result<Vec<u8>> {
    if is_compiled(onnx) {
        return Err(refused("this is compiled already; compile its ONNX"));
    }
    let (proto, model) = parse(onnx)?;
    let model = pin_input(model, config.input)?;
    let found = match config.native_stem {
        true => graph_match::stem::find(&proto, &model),
        false => None,
    };
    let (model, stem_bytes) = match found {
        Some((weights, outlet)) => {
            let runs = Stem::new_or_scalar(Arc::new(weights.clone()), config.input);
            if runs.is_none() {
                return Err(refused("the native stem cannot run this input size"));
            }
            let shape = weights.output_shape(config.input);
            (cut_stem(model, outlet, shape)?, stem::to_bytes(&weights))
        }
        None => (model, Vec::new()),
    };
    let nnef = framework();
    let tract = linked_tract(&nnef)?;
    let head = match config.native_normals {
        true => head_graphs(&proto, &model, config)?,
        false => None,
    };
    let mut payload = stem_bytes.clone();
    let (head_len, graph_len) = match head {
        Some((weights, before, after)) => {
            let head_bytes = normal_head::to_bytes(&weights);
            payload.extend_from_slice(&head_bytes);
            let first = write_graph(&nnef, before, &mut payload)?;
            write_graph(&nnef, after, &mut payload)?;
            (head_bytes.len(), first)
        }
        None => {
            let (typed, _) = typed_checked(model, config.input)?;
            write_graph(&nnef, typed, &mut payload)?;
            (0, 0)
        }
    };
    let header = format!(
        "{MAGIC}\n{KEY_FORMAT} {FORMAT_VERSION}\n{KEY_PRODUCER} {PRODUCER}\n\
         {KEY_TRACT} {tract}\n{KEY_HEIGHT} {}\n{KEY_WIDTH} {}\n{KEY_STEM} {}\n\
         {KEY_HEAD} {head_len}\n{KEY_GRAPH} {graph_len}\n{KEY_DIGEST} {}\n\n",
        config.input.height,
        config.input.width,
        stem_bytes.len(),
        sha256_hex(&payload)
    );
    let mut out = header.into_bytes();
    out.extend_from_slice(&payload);
    Ok(out)
}

/// The normal head's weights and the typed, checked graphs before and
/// after it, where the graph has the head and its sizes suit it.
fn head_graphs(
    proto: &tract_onnx::pb::ModelProto,
    model: &tract_onnx::prelude::InferenceModel,
    config: &ModelConfig,
) -> Result<Option<(normal_head::HeadWeights, TypedModel, TypedModel)>> {
    let Some((weights, cut)) = graph_match::normal_head::find(proto, model) else {
        return Ok(None);
    };
    let Some(native) = NormalHead::new_or_scalar(Arc::new(weights.clone()), config.input) else {
        return Ok(None);
    };
    let channels = weights.input_channels();
    let graphs = unwind_to_error("splitting the normal head", || {
        graph_match::normal_head::split(model, cut, channels, config.input)
    })?;
    let Some((before, after)) = graphs else {
        return Ok(None);
    };
    let before = unwind_to_error("type analysis", || before.into_typed())?;
    check_head_input(&before, native.input_shape())?;
    let after = unwind_to_error("type analysis", || after.into_typed())?;
    check_named_outputs(&after, config.input, &[DESCRIPTORS_NAME, LOGITS_NAME])?;
    Ok(Some((weights, before, after)))
}

/// Appends `typed`, decluttered, to `out` as an NNEF tar; its byte length.
fn write_graph(nnef: &Nnef, typed: TypedModel, out: &mut Vec<u8>) -> Result<usize> {
    let decluttered = unwind_to_error("decluttering", || typed.into_decluttered())?;
    let start = out.len();
    nnef.write_to_tar(&decluttered, &mut *out).map_err(|e| {
        Error::ModelInvalid(format!(
            "tract cannot store this graph as NNEF (int8 QDQ graphs, for one, \
                 cannot be compiled; load their ONNX): {e:#}"
        ))
    })?;
    Ok(out.len() - start)
}

/// The header fields and the payload of a compiled model.
struct Parts<'b> {
    tract: String,
    height: usize,
    width: usize,
    /// Bytes of the stem section at the start of the payload.
    stem: usize,
    /// Bytes of the head section after it.
    head: usize,
    /// Bytes of the first graph, when there is a head section.
    graph: usize,
    digest: String,
    payload: &'b [u8],
}

fn another_tract(found: &str, linked: &str) -> Error {
    refused(format!(
        "written with tract {found}, this build links tract {linked}: \
         compile it again (`liftfeat compile`)"
    ))
}

fn refused(why: impl std::fmt::Display) -> Error {
    Error::ModelInvalid(format!("compiled model: {why}"))
}

/// Splits and checks the header (not yet the digest).
fn parts(bytes: &[u8]) -> Result<Parts<'_>> {
    let end = bytes
        .windows(2)
        .take(MAX_HEADER)
        .position(|w| w == b"\n\n")
        .ok_or_else(|| refused(format!("no header end within the first {MAX_HEADER} bytes")))?;
    let header = std::str::from_utf8(&bytes[..end]).map_err(|_| refused("header is not UTF-8"))?;
    let mut lines = header.lines();
    if lines.next() != Some(MAGIC) {
        return Err(refused("bad first line"));
    }
    let mut field = |key: &str| -> Result<String> {
        let line = lines
            .next()
            .ok_or_else(|| refused(format!("header ends before `{key}`")))?;
        match line.split_once(' ') {
            Some((k, v)) if k == key => Ok(v.to_string()),
            _ => Err(refused(format!("expected `{key} ...`, found `{line}`"))),
        }
    };
    let format = field(KEY_FORMAT)?;
    if format != FORMAT_VERSION {
        return Err(refused(format!(
            "format {format}, this library reads {FORMAT_VERSION}"
        )));
    }
    let producer = field(KEY_PRODUCER)?;
    if producer != PRODUCER {
        return Err(refused(format!(
            "written by liftfeat {producer}, this is {PRODUCER}: compile it again (`liftfeat compile`)"
        )));
    }
    let tract = field(KEY_TRACT)?;
    let side = |key: &str, v: String| {
        v.parse::<usize>()
            .map_err(|_| refused(format!("bad {key} `{v}`")))
    };
    let height = side(KEY_HEIGHT, field(KEY_HEIGHT)?)?;
    let width = side(KEY_WIDTH, field(KEY_WIDTH)?)?;
    let stem = side(KEY_STEM, field(KEY_STEM)?)?;
    let head = side(KEY_HEAD, field(KEY_HEAD)?)?;
    let graph = side(KEY_GRAPH, field(KEY_GRAPH)?)?;
    let digest = field(KEY_DIGEST)?;
    Ok(Parts {
        tract,
        height,
        width,
        stem,
        head,
        graph,
        digest,
        payload: &bytes[end + 2..],
    })
}

/// Loads a compiled model for `config`, whose input size must be the
/// compiled one.
pub(super) fn load(bytes: &[u8], config: &ModelConfig) -> Result<Loaded> {
    let t0 = Instant::now();
    let parts = parts(bytes)?;
    if (parts.height, parts.width) != (config.input.height, config.input.width) {
        return Err(shape_err(
            "input of the compiled model",
            format!(
                "{}x{} (width x height asked for)",
                config.input.width, config.input.height
            ),
            format!(
                "{}x{} (compile it for this size)",
                parts.width, parts.height
            ),
        ));
    }
    let found = sha256_hex(parts.payload);
    if found != parts.digest {
        return Err(Error::ModelChecksum {
            model: "compiled model".to_string(),
            expected: parts.digest,
            found,
            listed_in: "its header".to_string(),
        });
    }
    let nnef = framework();
    let linked = linked_tract(&nnef)?;
    if parts.tract != linked {
        return Err(another_tract(&parts.tract, linked));
    }
    if parts.stem > parts.payload.len() {
        return Err(refused("its stem section is longer than the file"));
    }
    let (stem_bytes, payload) = parts.payload.split_at(parts.stem);
    if parts.head.saturating_add(parts.graph) > payload.len() {
        return Err(refused(
            "its head section and first graph are longer than the file",
        ));
    }
    let (head_bytes, payload) = payload.split_at(parts.head);
    let stem = match stem_bytes.is_empty() {
        true => None,
        false => {
            let weights = stem::from_bytes(stem_bytes)
                .ok_or_else(|| refused("its stem section has the wrong length"))?;
            let native = Stem::new_or_scalar(Arc::new(weights), config.input)
                .ok_or_else(|| refused("the native stem cannot run this input size"))?;
            Some(native)
        }
    };
    if head_bytes.is_empty() {
        let model = read_graph(&nnef, linked, payload)?;
        let t1 = Instant::now();
        let index = check_outputs(&model, config.input)?;
        let t2 = Instant::now();
        let mut model = model;
        unwind_to_error("optimisation", || model.optimize())?;
        let mut loaded = runnable(model, index, config.threads, [t0, t1, t2])?;
        loaded.stem = stem;
        return Ok(loaded);
    }
    let weights = normal_head::from_bytes(head_bytes)
        .ok_or_else(|| refused("its head section is no normal head's"))?;
    let native = NormalHead::new_or_scalar(Arc::new(weights), config.input)
        .ok_or_else(|| refused("the native normal head cannot run this input size"))?;
    let (first, second) = payload.split_at(parts.graph);
    let before = Front::Tract(read_graph(&nnef, linked, first)?);
    let after = AfterHead::Tract(read_graph(&nnef, linked, second)?);
    let t1 = Instant::now();
    let optimise = |mut m: TypedModel| {
        unwind_to_error("optimisation", || m.optimize())?;
        Ok(m)
    };
    let mut loaded = with_head(native, before, after, config, optimise, [t0, t1])?;
    loaded.stem = stem;
    Ok(loaded)
}

/// One NNEF graph of the payload, written by the `linked` tract.
fn read_graph(nnef: &Nnef, linked: &str, bytes: &[u8]) -> Result<TypedModel> {
    let model: TypedModel = unwind_to_error("reading the compiled graph", || {
        nnef.model_for_read(&mut Cursor::new(bytes))
    })
    .map_err(|e| match e {
        Error::ModelInvalid(why) => refused(format!("cannot read its graph: {why}")),
        other => other,
    })?;
    // The header is outside the digest: the graph's own record decides.
    match recorded_tract(&model) {
        Some(v) if v == linked => Ok(model),
        Some(v) => Err(another_tract(&v, linked)),
        None => Err(refused("its graph records no tract version")),
    }
}
