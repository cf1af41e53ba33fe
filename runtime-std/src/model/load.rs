//! Parsing, input pinning, shape checks and optimisation of an ONNX graph.

use std::io::Cursor;
use std::sync::Arc;
use std::time::Instant;

use liftfeat_core::view::GridSize;
use liftfeat_core::{CELL, DESCRIPTOR_DIM, KEYPOINT_CHANNELS, NORMAL_CHANNELS};
use rayon::ThreadPool;
use tract_onnx::pb;
use tract_onnx::prelude::{
    tract_linalg::multithread::Executor, Datum, Framework, InferenceFact, InferenceModel,
    InferenceModelExt, RunOptions, TypedModel, TypedRunnableModel,
};
use tract_onnx::tract_hir::infer::Factoid;
use tract_onnx::tract_hir::internal::DimLike;

use super::graph_match;
use super::outputs::{OutputIndex, OUTPUT_NAMES};
use super::proto_check;
use super::{LoadTimings, ModelConfig, DESCRIPTORS_NAME, INPUT_NAME, LOGITS_NAME};
use crate::error::{Error, Result};
use crate::native::conv_heads::ConvHeads;
use crate::native::fusion::Fusion;
use crate::native::lifting::Lifting;
use crate::native::normal_head::{self, NormalHead};
use crate::native::stem::Stem;

/// Rank of every input and output tensor (`N x C x H x W`).
const RANK: usize = 4;
/// Axis of the channels in `N x C x H x W`.
const CHANNEL_AXIS: usize = 1;

/// The result of [`load`].
pub(super) struct Loaded {
    /// What runs before the native normal head (or all of the graph).
    pub front: Front,
    pub index: OutputIndex,
    pub timings: LoadTimings,
    /// The native stem, when the front starts after it.
    pub stem: Option<Stem>,
    /// The native normal head, when the front stops before it.
    pub head: Option<LoadedHead>,
    /// The model's own thread pool (`threads > 1`), shared with tract.
    pub pool: Option<Arc<ThreadPool>>,
}

/// What runs from the stem's output (or the image) to the normal head's
/// input (or the graph's outputs): `P` is tract's part, a graph while
/// loading and a plan once loaded.
#[derive(Debug)]
pub(super) enum Front<P = Arc<TypedRunnableModel>> {
    /// tract's part.
    Tract(P),
    /// The native fusion, between the native stem and normal head.
    Native(Box<Fusion>),
}

/// A native normal head and what runs after it.
pub(super) struct LoadedHead {
    pub native: NormalHead,
    pub after: AfterHead<HeadPlan>,
}

/// A plan after the native normal head, and the positions of the outputs
/// it makes (`descriptors`, then `logits` where it makes them).
pub(super) struct HeadPlan {
    pub plan: Arc<TypedRunnableModel>,
    pub index: Vec<usize>,
}

/// What runs after the native normal head: `P` is tract's part, a graph
/// while loading and a plan once loaded.
#[derive(Debug)]
pub(super) enum AfterHead<P> {
    /// tract runs the keypoint and descriptor heads and the lifting, from
    /// the head's input and the normals.
    Tract(P),
    /// The native keypoint and descriptor heads; tract runs the lifting,
    /// from the raw descriptors and the normals, to `descriptors` alone.
    Heads(ConvHeads, P),
    /// The native heads and the native lifting: no tract after the head.
    Native(ConvHeads, Box<Lifting>),
}

impl<P> AfterHead<P> {
    /// The same with tract's part turned into `Q` by `f`, which is told
    /// whether the graph makes the logits too.
    pub fn try_map<Q>(self, f: impl FnOnce(P, bool) -> Result<Q>) -> Result<AfterHead<Q>> {
        Ok(match self {
            Self::Tract(p) => AfterHead::Tract(f(p, true)?),
            Self::Heads(heads, p) => AfterHead::Heads(heads, f(p, false)?),
            Self::Native(heads, lifting) => AfterHead::Native(heads, lifting),
        })
    }
}

impl std::fmt::Debug for HeadPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HeadPlan")
            .field("index", &self.index)
            .finish_non_exhaustive()
    }
}

fn invalid(e: tract_onnx::prelude::TractError) -> Error {
    Error::ModelInvalid(format!("{e:#}"))
}

pub(super) fn shape_err(
    what: impl Into<String>,
    expected: impl Into<String>,
    found: impl Into<String>,
) -> Error {
    Error::ModelShape {
        what: what.into(),
        expected: expected.into(),
        found: found.into(),
    }
}

/// Parses, checks and optimises `bytes` for the input size in `config`.
/// With `config.native_stem`, the graph's first stages run natively
/// when they match ([`graph_match::stem::find`]) and this CPU has a kernel; with
/// `config.native_normals`, so does the normal head
/// ([`graph_match::normal_head::find`]), between two tract plans, and with
/// `config.native_heads` as well, the keypoint and descriptor heads
/// ([`graph_match::conv_heads::find`]).
pub(super) fn load(bytes: &[u8], config: &ModelConfig) -> Result<Loaded> {
    let t0 = Instant::now();
    let (proto, model) = parse(bytes)?;
    let model = pin_input(model, config.input)?;
    let (model, stem) = match config.native_stem {
        true => split_stem(&proto, model, config)?,
        false => (model, None),
    };
    let split = match config.native_normals {
        true => split_head(&proto, &model, config)?,
        false => None,
    };
    let (stem, stem_output) = match stem {
        Some((stem, label)) => (Some(stem), Some(label)),
        None => (None, None),
    };
    let Some((native, cut, after)) = split else {
        let t1 = Instant::now();
        let (typed, index) = typed_checked(model, config.input)?;
        let t2 = Instant::now();
        let optimised = unwind_to_error("optimisation", || typed.into_optimized())?;
        let mut loaded = runnable(optimised, index, config.threads, [t0, t1, t2])?;
        loaded.stem = stem;
        return Ok(loaded);
    };
    let fusion = match (config.native_fusion, &stem, &stem_output) {
        (true, Some(stem), Some(x3)) => {
            split_fusion(&proto, &model, x3, cut, stem, &native, config)
        }
        _ => None,
    };
    // tract's graph up to the normal head, where the fusion is not native.
    let before = match fusion {
        Some(fusion) => Front::Native(Box::new(fusion)),
        None => Front::Tract(unwind_to_error("splitting the normal head", || {
            graph_match::normal_head::before(&model, cut)
        })?),
    };
    let t1 = Instant::now();
    let typed = |m: InferenceModel| unwind_to_error("type analysis", || m.into_typed());
    let before = match before {
        Front::Tract(m) => Front::Tract(typed(m)?),
        Front::Native(fusion) => Front::Native(fusion),
    };
    let after = after.try_map(|m, _| typed(m))?;
    let optimise = |m: TypedModel| unwind_to_error("optimisation", || m.into_optimized());
    let mut loaded = with_head(native, before, after, config, optimise, [t0, t1])?;
    loaded.stem = stem;
    Ok(loaded)
}

/// The native fusion from the stem's output `x3` to the normal head's
/// input (`cut.input`), where it can be had and fits between them.
fn split_fusion(
    proto: &pb::ModelProto,
    model: &InferenceModel,
    x3: &str,
    cut: graph_match::normal_head::HeadCut,
    stem: &Stem,
    head: &NormalHead,
    config: &ModelConfig,
) -> Option<Fusion> {
    let features = model.outlet_label(cut.input)?;
    let weights = graph_match::fusion::find(proto, model, x3, features)?;
    let fusion = Fusion::new(Arc::new(weights), config.input)?;
    let fits =
        fusion.input_shape() == stem.output_shape() && fusion.output_shape() == head.input_shape();
    fits.then_some(fusion)
}

/// The loaded model of the typed graphs before and after a native normal
/// head: checks them, optimises each with `optimise`, builds their plans.
/// `marks`: when loading started and when typing did.
pub(super) fn with_head(
    native: NormalHead,
    before: Front<TypedModel>,
    after: AfterHead<TypedModel>,
    config: &ModelConfig,
    optimise: impl Fn(TypedModel) -> Result<TypedModel>,
    [t0, t1]: [Instant; 2],
) -> Result<Loaded> {
    if let Front::Tract(before) = &before {
        check_head_input(before, native.input_shape())?;
    }
    let after = after.try_map(|m, logits| {
        let wanted: &[&str] = match logits {
            true => &[DESCRIPTORS_NAME, LOGITS_NAME],
            false => &[DESCRIPTORS_NAME],
        };
        let index = check_named_outputs(&m, config.input, wanted)?;
        Ok((m, index))
    })?;
    let t2 = Instant::now();
    let pool = thread_pool(config.threads)?;
    let options = run_options(&pool);
    let front = match before {
        Front::Tract(m) => {
            let plan = optimise(m)?
                .into_runnable_with_options(&options)
                .map_err(invalid)?;
            Front::Tract(plan)
        }
        Front::Native(fusion) => Front::Native(fusion),
    };
    let after = after.try_map(|(m, index), _| {
        let plan = optimise(m)?
            .into_runnable_with_options(&options)
            .map_err(invalid)?;
        Ok(HeadPlan { plan, index })
    })?;
    Ok(Loaded {
        front,
        index: OutputIndex([0, 1, 2]),
        timings: LoadTimings {
            parse: t1 - t0,
            typing: t2 - t1,
            optimise: t2.elapsed(),
        },
        stem: None,
        head: Some(LoadedHead { native, after }),
        pool,
    })
}

/// The native normal head, where it sits, and what runs after it: the
/// native keypoint and descriptor heads and lifting where `config` asks
/// for them and they can be had, else tract's graph; `None` where the head
/// cannot be had.
fn split_head(
    proto: &pb::ModelProto,
    model: &InferenceModel,
    config: &ModelConfig,
) -> Result<
    Option<(
        NormalHead,
        graph_match::normal_head::HeadCut,
        AfterHead<InferenceModel>,
    )>,
> {
    let Some((weights, cut)) = graph_match::normal_head::find(proto, model) else {
        return Ok(None);
    };
    let channels = weights.input_channels();
    let Some(native) = NormalHead::new(Arc::new(weights), config.input) else {
        return Ok(None);
    };
    let heads = match config.native_heads {
        true => split_heads(proto, model, cut, config)?,
        false => None,
    };
    if let Some(after) = heads {
        return Ok(Some((native, cut, after)));
    }
    let after = unwind_to_error("splitting the normal head", || {
        graph_match::normal_head::after(model, cut, channels, config.input)
    })?;
    Ok(after.map(|after| (native, cut, AfterHead::Tract(after))))
}

/// The native keypoint and descriptor heads and what runs after them (the
/// native lifting, or tract's graph of it), where the heads can be had.
fn split_heads(
    proto: &pb::ModelProto,
    model: &InferenceModel,
    cut: graph_match::normal_head::HeadCut,
    config: &ModelConfig,
) -> Result<Option<AfterHead<InferenceModel>>> {
    let Some((weights, heads_cut)) = graph_match::conv_heads::find(proto, model, cut.input) else {
        return Ok(None);
    };
    let Some(heads) = ConvHeads::new(Arc::new(weights), config.input) else {
        return Ok(None);
    };
    let lifting = match (
        config.native_lifting,
        model.outlet_label(heads_cut.raw_descriptors),
    ) {
        (true, Some(raw)) => graph_match::lifting::find(proto, model, raw)
            .and_then(|w| Lifting::new(Arc::new(w), config.input)),
        _ => None,
    };
    if let Some(lifting) = lifting {
        return Ok(Some(AfterHead::Native(heads, Box::new(lifting))));
    }
    let shapes = [
        heads.descriptors_shape(),
        normal_head::output_shape(config.input),
    ];
    let after = unwind_to_error("splitting the keypoint and descriptor heads", || {
        graph_match::conv_heads::after(model, heads_cut, cut.output, shapes)
    })?;
    Ok(after.map(|after| AfterHead::Heads(heads, after)))
}

/// Checks that the graph before the head ends in its input.
pub(super) fn check_head_input(before: &TypedModel, shape: [usize; 4]) -> Result<()> {
    let outlets = before.output_outlets().map_err(invalid)?;
    let fact = match outlets {
        [one] => before.outlet_fact(*one).map_err(invalid)?,
        _ => {
            return Err(shape_err(
                "normal head inputs",
                "one",
                outlets.len().to_string(),
            ))
        }
    };
    if fact.datum_type != f32::datum_type() || fact.shape.as_concrete() != Some(&shape[..]) {
        return Err(shape_err(
            "normal head input",
            format!("f32 {shape:?}"),
            format!("{fact:?}"),
        ));
    }
    Ok(())
}

/// The graph without its stem, and the stem with the name of its output
/// tensor, where both can be had; otherwise the graph unchanged.
fn split_stem(
    proto: &pb::ModelProto,
    model: InferenceModel,
    config: &ModelConfig,
) -> Result<(InferenceModel, Option<(Stem, String)>)> {
    let Some((weights, outlet)) = graph_match::stem::find(proto, &model) else {
        return Ok((model, None));
    };
    let label = model.outlet_label(outlet).map(str::to_string);
    match (Stem::new(Arc::new(weights), config.input), label) {
        (Some(native), Some(label)) => {
            let shape = native.output_shape();
            Ok((cut_stem(model, outlet, shape)?, Some((native, label))))
        }
        _ => Ok((model, None)),
    }
}

/// `model` starting at `outlet`, the stem's output of `shape`.
pub(super) fn cut_stem(
    model: InferenceModel,
    outlet: tract_onnx::prelude::OutletId,
    shape: [usize; 4],
) -> Result<InferenceModel> {
    unwind_to_error("cutting the stem", || {
        graph_match::stem::cut(model, outlet, shape)
    })
}

/// The checked protobuf of ONNX `bytes` and tract's graph of it.
pub(super) fn parse(bytes: &[u8]) -> Result<(pb::ModelProto, InferenceModel)> {
    let onnx = tract_onnx::onnx();
    let proto = onnx
        .proto_model_for_read(&mut Cursor::new(bytes))
        .map_err(invalid)?;
    proto_check::check(&proto)?;
    let model = unwind_to_error("parsing", || onnx.model_for_proto_model(&proto))?;
    Ok((proto, model))
}

/// Types a pinned graph and checks its outputs for `input`.
pub(super) fn typed_checked(
    model: InferenceModel,
    input: GridSize,
) -> Result<(TypedModel, OutputIndex)> {
    let typed = unwind_to_error("type analysis", || model.into_typed())?;
    let index = check_outputs(&typed, input)?;
    Ok((typed, index))
}

/// The runnable plan of an optimised graph on `threads`, with the load
/// timings from `marks` (started, parsed, typed) to now.
pub(super) fn runnable(
    optimised: TypedModel,
    index: OutputIndex,
    threads: usize,
    marks: [Instant; 3],
) -> Result<Loaded> {
    let [t0, t1, t2] = marks;
    let pool = thread_pool(threads)?;
    let options = run_options(&pool);
    let plan = optimised
        .into_runnable_with_options(&options)
        .map_err(invalid)?;
    let t3 = Instant::now();
    Ok(Loaded {
        front: Front::Tract(plan),
        index,
        timings: LoadTimings {
            parse: t1 - t0,
            typing: t2 - t1,
            optimise: t3 - t2,
        },
        stem: None,
        head: None,
        pool,
    })
}

/// tract's run options with the model's pool.
fn run_options(pool: &Option<Arc<ThreadPool>>) -> RunOptions {
    RunOptions {
        executor: pool.clone().map(Executor::MultiThread),
        ..RunOptions::default()
    }
}

/// Runs one tract stage on untrusted graph data; a panic inside tract (one
/// the checks before it did not foresee) becomes [`Error::ModelInvalid`].
/// Only where panics unwind: the board profiles' `panic = "abort"` aborts.
pub(super) fn unwind_to_error<T>(
    stage: &str,
    f: impl FnOnce() -> tract_onnx::prelude::TractResult<T>,
) -> Result<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r.map_err(invalid),
        Err(payload) => {
            let why = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown".to_string());
            Err(Error::ModelInvalid(format!(
                "tract panicked during {stage}: {why}"
            )))
        }
    }
}

/// A private thread pool for `threads > 1`, none (the calling thread)
/// otherwise. More threads than the cores available are clamped to them:
/// the extra threads would only contend for the same cores, and each costs
/// a stack and tract's scratch.
fn thread_pool(threads: usize) -> Result<Option<Arc<ThreadPool>>> {
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get);
    let threads = threads.min(cores);
    if threads <= 1 {
        return Ok(None);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("liftfeat-tract-{i}"))
        .build()
        .map_err(|e| Error::ThreadPool {
            threads,
            reason: e.to_string(),
        })?;
    Ok(Some(Arc::new(pool)))
}

/// Checks the single `image` input (`1 x 1 x ? x ?`, f32 or untyped) and
/// pins it to `1 x 1 x H x W`.
pub(super) fn pin_input(model: InferenceModel, input: GridSize) -> Result<InferenceModel> {
    let outlets = model.input_outlets().map_err(invalid)?;
    if outlets.len() != 1 {
        return Err(shape_err(
            "inputs",
            format!("one input `{INPUT_NAME}`"),
            format!("{} inputs", outlets.len()),
        ));
    }
    let name = &model.node(outlets[0].node).name;
    if name != INPUT_NAME {
        return Err(shape_err(
            "input name",
            format!("`{INPUT_NAME}`"),
            format!("`{name}`"),
        ));
    }
    let fact = model.input_fact(0).map_err(invalid)?;
    let what = format!("input `{INPUT_NAME}`");
    let expected = format!(
        "f32 [1, 1, {}, {}] (dimensions may be symbolic)",
        input.height, input.width
    );
    let found = fact.format_dt_shape();
    if let Some(dt) = fact.datum_type.concretize() {
        if dt != f32::datum_type() {
            return Err(shape_err(what, expected, found));
        }
    }
    if let Some(dims) = fact.shape.concretize() {
        let wanted = [1, 1, input.height, input.width];
        let rank_ok = dims.len() == RANK;
        let dims_ok = rank_ok
            && dims
                .iter()
                .zip(wanted)
                .all(|(d, w)| d.to_usize().map_or(true, |v| v == w));
        if !dims_ok {
            return Err(shape_err(what, expected, found));
        }
    } else if fact
        .shape
        .rank()
        .concretize()
        .is_some_and(|r| r != RANK as i64)
    {
        return Err(shape_err(what, expected, found));
    }
    let pinned = InferenceFact::dt_shape(f32::datum_type(), [1, 1, input.height, input.width]);
    model.with_input_fact(0, pinned).map_err(invalid)
}

/// Finds the three named outputs and checks their types and shapes.
pub(super) fn check_outputs(model: &TypedModel, input: GridSize) -> Result<OutputIndex> {
    let index = check_named_outputs(model, input, &OUTPUT_NAMES)?;
    Ok(OutputIndex([index[0], index[1], index[2]]))
}

/// Finds the outputs `wanted` (some of [`OUTPUT_NAMES`], in its order) and
/// checks their types and shapes; their positions, in the order of `wanted`.
pub(super) fn check_named_outputs(
    model: &TypedModel,
    input: GridSize,
    wanted: &[&str],
) -> Result<Vec<usize>> {
    let outlets = model.output_outlets().map_err(invalid)?;
    let names: Vec<String> = outlets
        .iter()
        .map(|o| {
            model
                .outlet_label(*o)
                .unwrap_or(&model.node(o.node).name)
                .to_string()
        })
        .collect();
    let (ch, cw) = (input.height / CELL, input.width / CELL);
    let shape_of = |name: &str| match name {
        DESCRIPTORS_NAME => [1, DESCRIPTOR_DIM, ch, cw],
        LOGITS_NAME => [1, KEYPOINT_CHANNELS, ch, cw],
        _ => [1, NORMAL_CHANNELS, input.height, input.width],
    };
    let mut index = vec![0usize; wanted.len()];
    for (slot, want_name) in wanted.iter().enumerate() {
        index[slot] = names
            .iter()
            .position(|n| n == want_name)
            .ok_or_else(|| shape_err("outputs", format!("{wanted:?}"), format!("{names:?}")))?;
    }
    for (want_name, &pos) in wanted.iter().zip(&index) {
        let want_shape = shape_of(want_name);
        let fact = model.outlet_fact(outlets[pos]).map_err(invalid)?;
        let shape = fact.shape.as_concrete();
        if *want_name == DESCRIPTORS_NAME {
            check_descriptor_dim(shape)?;
        }
        if !fact.datum_type.is_float() || shape != Some(&want_shape[..]) {
            return Err(shape_err(
                format!("output `{want_name}`"),
                format!("float {want_shape:?}"),
                format!("{fact:?}"),
            ));
        }
    }
    Ok(index)
}

/// Refuses a model trained for another descriptor length: its `descriptors`
/// output has a channel count other than [`DESCRIPTOR_DIM`].
fn check_descriptor_dim(shape: Option<&[usize]>) -> Result<()> {
    match shape {
        Some(dims) if dims.len() == RANK && dims[CHANNEL_AXIS] != DESCRIPTOR_DIM => Err(shape_err(
            "descriptor size (channels of output `descriptors`)",
            format!(
                "{DESCRIPTOR_DIM} (this library matches {DESCRIPTOR_DIM}-dimensional descriptors)"
            ),
            format!("{} (shape {dims:?})", dims[CHANNEL_AXIS]),
        )),
        _ => Ok(()),
    }
}
