//! The LiftFeat network on tract: load an ONNX graph, pin its input size,
//! optimise it once, and run it as a [`Backend`] of `liftfeat-core`.
//!
//! # Threads
//! [`Model`] is `Send` but runs one frame at a time (`&mut self`). For
//! several threads, give each thread its own model: [`Model::fork`] shares
//! the optimised plan (no re-loading) and adds a fresh run state. tract's
//! matrix products can also use a thread pool of their own
//! ([`ModelConfig::threads`]).

pub mod checkpoint;
mod compiled;
mod graph_match;
mod head;
pub mod integrity;
mod load;
mod outputs;
mod precision;
mod proto_check;
mod vector_state;

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use liftfeat_core::backend::{Backend, NetworkOutputs};
use liftfeat_core::view::GridSize;
use liftfeat_core::INPUT_MULTIPLE;
use rayon::ThreadPool;
use tract_onnx::prelude::tract_linalg::multithread::{current_tract_executor, Executor};
use tract_onnx::prelude::{IntoTValue, TValue, TVec, Tensor, TypedRunnableModel, TypedSimpleState};

use crate::error::{Error, Result};
use crate::native::{fusion, stem};
use head::Head;
use outputs::{OutputIndex, OutputStore};
pub use precision::{ModelPrecision, UnknownPrecision};

/// Name of the network input in the exported graph.
pub const INPUT_NAME: &str = "image";
/// Name of the descriptor-map output (`1 x 64 x H/8 x W/8`).
pub const DESCRIPTORS_NAME: &str = "descriptors";
/// Name of the keypoint-logits output (`1 x 65 x H/8 x W/8`).
pub const LOGITS_NAME: &str = "logits";
/// Name of the normal-map output (`1 x 3 x H x W`).
pub const NORMALS_NAME: &str = "normals";

/// How to prepare a model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct ModelConfig {
    /// Network input size in pixels; both sides positive multiples of 32.
    pub input: GridSize,
    /// Threads for tract's matrix products and the native layers: 1 = the
    /// calling thread only. More than the cores available are clamped to
    /// them when the model is loaded.
    pub threads: usize,
    /// Run the network's first stages with liftfeat's own SIMD kernels
    /// where the graph and the CPU allow (default); `false` leaves the
    /// whole graph to tract, and [`Model::compile`] then keeps the stem in
    /// the compiled graph. See [`Model::native_stem`].
    pub native_stem: bool,
    /// Run the normal head with liftfeat's own SIMD kernels where the graph
    /// and the CPU allow (default); `false` leaves it to tract, and
    /// [`Model::compile`] then keeps the head in the compiled graph. See
    /// [`Model::native_normals`].
    pub native_normals: bool,
    /// Run the keypoint and descriptor heads with liftfeat's own SIMD
    /// kernels where the graph and the CPU allow and the normal head is
    /// native too (default); `false` leaves them to tract. Compiled models
    /// always leave them to tract. See [`Model::native_heads`].
    pub native_heads: bool,
    /// Run the lifting (3D-GFL and the descriptors' normalisation) with
    /// liftfeat's own kernels where the graph and the CPU allow and the
    /// keypoint and descriptor heads are native too (default); `false`
    /// leaves it to tract. See [`Model::native_lifting`].
    pub native_lifting: bool,
    /// Run stages 4-5 and the fusion with liftfeat's own SIMD kernels
    /// where the graph and the CPU allow and the stem and normal head are
    /// native too (default); `false` leaves them to tract. See
    /// [`Model::native_fusion`].
    pub native_fusion: bool,
}

impl ModelConfig {
    /// A single-threaded model with input `height x width` pixels.
    pub const fn new(height: usize, width: usize) -> Self {
        Self {
            input: GridSize::new(height, width),
            threads: 1,
            native_stem: true,
            native_normals: true,
            native_heads: true,
            native_lifting: true,
            native_fusion: true,
        }
    }

    /// The smallest input that holds a `width x height` image: each side
    /// rounded up to a multiple of 32, as the reference pipeline pads.
    pub const fn for_image(width: usize, height: usize) -> Self {
        Self::new(padded_side(height), padded_side(width))
    }

    /// Sets the number of threads (0 is treated as 1).
    pub const fn with_threads(mut self, threads: usize) -> Self {
        self.threads = if threads == 0 { 1 } else { threads };
        self
    }

    /// Turns the native stem on (the default) or off.
    pub const fn with_native_stem(mut self, native: bool) -> Self {
        self.native_stem = native;
        self
    }

    /// Turns the native normal head on (the default) or off.
    pub const fn with_native_normals(mut self, native: bool) -> Self {
        self.native_normals = native;
        self
    }

    /// Turns the native keypoint and descriptor heads on (the default) or
    /// off.
    pub const fn with_native_heads(mut self, native: bool) -> Self {
        self.native_heads = native;
        self
    }

    /// Turns the native lifting on (the default) or off.
    pub const fn with_native_lifting(mut self, native: bool) -> Self {
        self.native_lifting = native;
        self
    }

    /// Turns the native stages 4-5 and fusion on (the default) or off.
    pub const fn with_native_fusion(mut self, native: bool) -> Self {
        self.native_fusion = native;
        self
    }

    /// Checks the input size.
    ///
    /// # Errors
    /// [`Error::InputSize`] if a side is zero or not a multiple of 32.
    pub fn validate(&self) -> Result<()> {
        let ok = |s: usize| s > 0 && s.is_multiple_of(INPUT_MULTIPLE);
        if ok(self.input.height) && ok(self.input.width) {
            Ok(())
        } else {
            Err(Error::InputSize {
                width: self.input.width,
                height: self.input.height,
                multiple: INPUT_MULTIPLE,
            })
        }
    }
}

/// `side` rounded up to the next multiple of [`INPUT_MULTIPLE`] (saturating).
pub const fn padded_side(side: usize) -> usize {
    match side.checked_next_multiple_of(INPUT_MULTIPLE) {
        Some(s) => s,
        None => usize::MAX - usize::MAX % INPUT_MULTIPLE,
    }
}

/// How long loading took.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LoadTimings {
    /// Parsing the ONNX protobuf.
    pub parse: Duration,
    /// Shape inference, typing and checking the outputs.
    pub typing: Duration,
    /// tract's optimisation and plan building.
    pub optimise: Duration,
}

impl LoadTimings {
    /// Sum of all stages.
    pub fn total(&self) -> Duration {
        self.parse + self.typing + self.optimise
    }
}

/// How long each part of the network took in the last run
/// ([`Model::part_timings`]): each native part, and tract's plans
/// together; a part that did not run is zero.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub struct PartTimings {
    /// The native stem (the input normalisation and the first stages).
    pub stem: Duration,
    /// The native stages 4-5 and fusion.
    pub fusion: Duration,
    /// The native normal head.
    pub normal_head: Duration,
    /// The native keypoint and descriptor heads.
    pub heads: Duration,
    /// The native lifting.
    pub lifting: Duration,
    /// tract's plans, whatever parts they ran.
    pub tract: Duration,
}

/// A loaded, optimised LiftFeat network with a pinned `1 x 1 x H x W` input.
#[derive(Debug)]
pub struct Model {
    /// What runs before the native normal head (or all of the graph).
    front: Front,
    config: ModelConfig,
    index: OutputIndex,
    outputs: OutputStore,
    timings: LoadTimings,
    /// The native stem and its output buffer, when the plan starts after it.
    stem: Option<(stem::Stem, Vec<f32>)>,
    /// The native normal head and the plan after it, when the plan stops
    /// before it.
    head: Option<Head>,
    /// The model's own thread pool (`threads > 1`), shared with tract.
    pool: Option<Arc<ThreadPool>>,
    /// Each part's time in the last run.
    parts: PartTimings,
}

impl Model {
    /// Loads an ONNX file, verifying its SHA-256 against a sidecar
    /// `<file>.sha256` or a `SHA256SUMS` in the same directory when one names
    /// it ([`integrity::read_verified`]).
    ///
    /// # Errors
    /// [`Error::ModelRead`] if the file cannot be read,
    /// [`Error::ModelChecksum`] if it does not match its recorded digest,
    /// [`Error::ModelChecksumFile`] for a malformed checksum file, otherwise
    /// as [`Model::from_bytes`].
    pub fn from_path(path: impl AsRef<Path>, config: ModelConfig) -> Result<Self> {
        let path = path.as_ref();
        let bytes = integrity::read_verified(path)?;
        checkpoint::refuse_checkpoint(&path.display().to_string(), &bytes)?;
        Self::from_bytes(&bytes, config)
    }

    /// Loads an ONNX model held in memory, or a compiled model
    /// ([`Model::compile`]) whose input size is that of `config`.
    ///
    /// # Errors
    /// [`Error::Config`] for a bad `LIFTFEAT_ISA` ([`crate::isa::ISA_ENV`]),
    /// [`Error::InputSize`] for a bad `config`, [`Error::ModelInvalid`] for a
    /// PyTorch checkpoint (with the command that exports it) or if the
    /// bytes are not an ONNX graph tract can run, [`Error::ModelShape`] if
    /// its input or outputs are not those of LiftFeat, [`Error::ThreadPool`]
    /// if the thread pool cannot be created.
    pub fn from_bytes(bytes: &[u8], config: ModelConfig) -> Result<Self> {
        config.validate()?;
        crate::isa::apply_isa_env()?;
        checkpoint::refuse_checkpoint("the model", bytes)?;
        let loaded = if compiled::is_compiled(bytes) {
            compiled::load(bytes, &config)?
        } else {
            load::load(bytes, &config)?
        };
        Ok(Self {
            front: Front::new(loaded.front)?,
            config,
            index: loaded.index,
            outputs: OutputStore::default(),
            timings: loaded.timings,
            stem: loaded.stem.map(with_buffer),
            head: loaded.head.map(Head::new).transpose()?,
            pool: loaded.pool,
            parts: PartTimings::default(),
        })
    }

    /// Loads the trained default model compiled into this library, after
    /// checking it against the digest recorded in `models/SHA256SUMS` at
    /// build time (hashed once per process).
    ///
    /// # Errors
    /// [`Error::ModelChecksum`] if the compiled-in bytes do not match the
    /// recorded digest, otherwise as [`Model::from_bytes`].
    #[cfg(feature = "embedded-model")]
    pub fn embedded(config: ModelConfig) -> Result<Self> {
        Self::embedded_with_precision(config, ModelPrecision::Fp32)
    }

    /// The embedded model of `precision` ([`crate::embedded_model`]) for
    /// the input size of `config`. The int8 model has no native stem or
    /// normal head: tract runs all of it.
    ///
    /// # Errors
    /// As [`Model::embedded`].
    #[cfg(feature = "embedded-model")]
    pub fn embedded_with_precision(config: ModelConfig, precision: ModelPrecision) -> Result<Self> {
        Self::from_bytes(crate::embedded::embedded_model(precision)?, config)
    }

    /// Compiles an ONNX model for the input size of `config`: the bytes of
    /// a file that [`Model::from_bytes`] and [`Model::from_path`] load with
    /// tract's code generation only, skipping ONNX parsing, typing and
    /// decluttering (faster for graphs the native parts do not take; the
    /// default model loads and runs faster from its ONNX, whose every part
    /// is native: BENCHMARKS.md, "Compiled models"). The file holds one
    /// input size and is read only by this liftfeat version; its header
    /// carries the SHA-256 of the graph, checked at load. Only float graphs
    /// compile: tract 0.23 cannot store int8 QDQ graphs as NNEF. The file
    /// carries the native stem and normal head where the graph has them and
    /// `config` asks for them, and then always runs them; tract runs the
    /// rest.
    ///
    /// # Errors
    /// [`Error::InputSize`] for a bad `config`, otherwise as
    /// [`Model::from_bytes`] for the ONNX bytes, and
    /// [`Error::ModelInvalid`] for a graph that tract cannot store.
    pub fn compile(onnx: &[u8], config: ModelConfig) -> Result<Vec<u8>> {
        config.validate()?;
        compiled::compile(onnx, &config)
    }

    /// A second model sharing this one's optimised plan, with its own run
    /// state and buffers: the cheap way to get one model per thread.
    ///
    /// # Errors
    /// [`Error::ModelInvalid`] if tract cannot create a run state.
    pub fn fork(&self) -> Result<Self> {
        Ok(Self {
            front: self.front.fork()?,
            config: self.config,
            index: self.index,
            outputs: OutputStore::default(),
            timings: LoadTimings::default(),
            stem: self.stem.as_ref().map(|(s, _)| with_buffer(s.fork())),
            head: self.head.as_ref().map(Head::fork).transpose()?,
            pool: self.pool.clone(),
            parts: PartTimings::default(),
        })
    }

    /// The configuration the model was prepared with.
    pub fn config(&self) -> ModelConfig {
        self.config
    }

    /// Whether the network's input normalisation and first stages (two or
    /// three of MODEL.md §2) run natively (liftfeat's kernels) and tract
    /// runs the rest. For ONNX
    /// graphs that start with LiftFeat's float stem (not the int8 graphs),
    /// on x86-64 with AVX2 + FMA or AVX-512F and on aarch64, unless
    /// [`ModelConfig::native_stem`] is off. A model compiled with the stem
    /// ([`Model::compile`]) always runs it, in plain Rust where the CPU has
    /// no SIMD kernel.
    pub fn native_stem(&self) -> bool {
        self.stem.is_some()
    }

    /// Whether the network's normal head runs natively (liftfeat's
    /// kernels) between two tract plans. For ONNX graphs with the normal
    /// head as LiftFeat's exporter or PyTorch's plain export writes it (not
    /// the int8 graphs), on x86-64 with AVX2 + FMA or AVX-512F and on
    /// aarch64, unless [`ModelConfig::native_normals`] is off. A model
    /// compiled with the head ([`Model::compile`]) always runs it, in plain
    /// Rust where the CPU has no SIMD kernel.
    pub fn native_normals(&self) -> bool {
        self.head.is_some()
    }

    /// Whether the network's keypoint and descriptor heads run natively
    /// (liftfeat's kernels), beside a native normal head
    /// ([`Model::native_normals`]), so that tract runs only the lifting
    /// after them: for ONNX graphs whose heads are chains of 3x3
    /// convolutions and ReLUs, on CPUs with a SIMD kernel for the 1/8 map's
    /// width (a multiple of 8 cells on x86-64 and aarch64), unless
    /// [`ModelConfig::native_heads`] is off. Never for compiled models.
    pub fn native_heads(&self) -> bool {
        self.head.as_ref().is_some_and(|h| h.native_heads())
    }

    /// Whether the network's lifting (3D-GFL and the descriptors' L2
    /// normalisation) runs natively (liftfeat's kernels), after native
    /// keypoint and descriptor heads ([`Model::native_heads`]), so that
    /// tract runs nothing after the normal head: for ONNX graphs whose
    /// lifting is in the form `tools/liftfeat/export.py` writes, unless
    /// [`ModelConfig::native_lifting`] is off. Never for compiled models.
    pub fn native_lifting(&self) -> bool {
        self.head.as_ref().is_some_and(|h| h.native_lifting())
    }

    /// Whether stages 4-5 and the fusion run natively (liftfeat's
    /// kernels), between the native stem and normal head: for ONNX graphs
    /// whose part is in the form `tools/liftfeat/export.py` writes, on
    /// CPUs with a SIMD kernel, unless [`ModelConfig::native_fusion`] is
    /// off. With the native heads and lifting too, tract runs no part of
    /// the network: it only parses the graph. Never for compiled models.
    pub fn native_fusion(&self) -> bool {
        matches!(self.front, Front::Native(_))
    }

    /// How long each part of the network took in the last run (all zero
    /// before the first).
    pub fn part_timings(&self) -> PartTimings {
        self.parts
    }

    /// How long loading this model took (zero for a [`Model::fork`]).
    pub fn load_timings(&self) -> LoadTimings {
        self.timings
    }

    /// Runs the network and keeps its outputs inside the model.
    fn run(&mut self, image: &[f32]) -> Result<()> {
        let GridSize { height, width } = self.config.input;
        let expected = height * width;
        if image.len() != expected {
            return Err(Error::InputLength {
                expected,
                actual: image.len(),
            });
        }
        let inference = |e: tract_onnx::prelude::TractError| Error::Inference(format!("{e:#}"));
        // The model's pool, or tract's default one (a board's).
        let default = match current_tract_executor() {
            Executor::MultiThread(pool) => Some(pool),
            _ => None,
        };
        let pool = self.pool.as_ref().or(default.as_ref()).map(|p| &**p);
        let mut parts = PartTimings::default();
        let t0 = Instant::now();
        let (input, shape, from_stem): (&[f32], [usize; 4], bool) = match &mut self.stem {
            Some((stem, out)) => {
                stem.run(image, out, pool);
                parts.stem = t0.elapsed();
                (out, stem.output_shape(), true)
            }
            None => (image, [1, 1, height, width], false),
        };
        let t1 = Instant::now();
        let outputs = match &mut self.front {
            Front::Tract(_, state) => {
                let tensor = Tensor::from_shape(&shape, input).map_err(inference)?;
                let inputs: TVec<TValue> = std::iter::once(tensor.into_tvalue()).collect();
                let outputs = state.run(inputs).map_err(inference);
                vector_state::clear_upper_halves();
                parts.tract = t1.elapsed();
                outputs?
            }
            Front::Native(fusion) => {
                if !from_stem || input.len() != fusion.input_shape().iter().product::<usize>() {
                    return Err(Error::Inference(
                        "the native fusion reads the native stem's output".into(),
                    ));
                }
                let features =
                    head::filled(&fusion.output_shape(), |out| fusion.run(input, out, pool))?;
                parts.fusion = t1.elapsed();
                std::iter::once(features).collect()
            }
        };
        let outputs = match &mut self.head {
            Some(head) => head.run(outputs, self.config.input, pool, &mut parts)?,
            None => outputs,
        };
        self.parts = parts;
        self.outputs.store(outputs, &self.index)?;
        Ok(())
    }
}

/// What runs from the stem's output (or the image) to the normal head's
/// input (or all outputs).
#[derive(Debug)]
enum Front {
    /// tract's plan and its run state.
    Tract(Arc<TypedRunnableModel>, TypedSimpleState),
    /// The native fusion.
    Native(Box<fusion::Fusion>),
}

impl Front {
    fn new(loaded: load::Front) -> Result<Self> {
        Ok(match loaded {
            load::Front::Tract(plan) => {
                let state = plan.spawn().map_err(invalid)?;
                Self::Tract(plan, state)
            }
            load::Front::Native(fusion) => Self::Native(fusion),
        })
    }

    fn fork(&self) -> Result<Self> {
        Ok(match self {
            Self::Tract(plan, _) => Self::Tract(Arc::clone(plan), plan.spawn().map_err(invalid)?),
            Self::Native(fusion) => Self::Native(Box::new(fusion.fork())),
        })
    }
}

/// A tract error as [`Error::ModelInvalid`].
fn invalid(e: tract_onnx::prelude::TractError) -> Error {
    Error::ModelInvalid(format!("{e:#}"))
}

/// A stem with its output buffer.
fn with_buffer(stem: stem::Stem) -> (stem::Stem, Vec<f32>) {
    let len = stem.output_shape().iter().product();
    (stem, vec![0.0; len])
}

impl Backend for Model {
    type Error = Error;

    fn input_size(&self) -> GridSize {
        self.config.input
    }

    /// Runs the network on a preprocessed `H x W` gray image.
    ///
    /// # Errors
    /// [`Error::InputLength`] for a wrong input length, [`Error::Inference`]
    /// if tract fails, [`Error::NonFiniteOutput`] if an output holds NaN or
    /// infinity.
    fn infer(&mut self, image: &[f32]) -> Result<NetworkOutputs<'_>> {
        self.run(image)?;
        self.outputs.views(self.config.input)
    }
}
