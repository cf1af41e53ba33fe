//! Loader for the parity fixtures in `tests/data/parity/*` (format in
//! `tests/data/README.md`): a manifest plus raw little-endian C-order arrays.
#![deny(missing_docs)]
// Test support: a broken fixture is a failed test, so panicking is the intent.
#![allow(clippy::panic)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use liftfeat_core::backend::{Backend, NetworkOutputs};
use liftfeat_core::view::{DescriptorMapView, GridSize, LogitsView, NormalMapView};
use liftfeat_core::{CELL, DESCRIPTOR_DIM};
use serde::Deserialize;

/// Bytes of one `float32` / `int32` element.
const ELEMENT_BYTES: usize = 4;

/// Height and width in pixels, as the manifest writes them.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
pub struct Size {
    /// Rows.
    pub height: usize,
    /// Columns.
    pub width: usize,
}

/// The exported model of a fixture set.
#[derive(Clone, Debug, Deserialize)]
pub struct ModelEntry {
    /// ONNX file name, relative to the fixture folder.
    pub file: String,
    /// Input name.
    pub input: String,
    /// Input shape `[1, 1, H, W]`.
    pub input_shape: Vec<usize>,
    /// Output names.
    pub outputs: Vec<String>,
}

/// Smallest score distances to a detection decision boundary.
#[derive(Clone, Copy, Debug, Deserialize)]
pub struct Margins {
    /// Smallest |score - threshold| over the pixels that are 5x5 maxima.
    pub threshold: f32,
    /// Smallest |score - max of the rest of its window| over pixels above the threshold.
    pub nms: f32,
}

/// One array of the manifest.
#[derive(Clone, Debug, Deserialize)]
pub struct TensorEntry {
    /// File name, relative to the fixture folder.
    pub file: String,
    /// `float32` or `int32`.
    pub dtype: String,
    /// C-order shape.
    pub shape: Vec<usize>,
}

/// `manifest.json`, the fields the tests use.
#[derive(Clone, Debug, Deserialize)]
pub struct Manifest {
    /// The exported model.
    pub model: ModelEntry,
    /// Input images by side (`left`, `right`), relative to the fixture folder.
    pub images: BTreeMap<String, String>,
    /// Size of the input images.
    pub original_size: Size,
    /// Their size padded to multiples of 32.
    pub padded_size: Size,
    /// Detection threshold of the reference run.
    pub detection_threshold: f32,
    /// NMS window side of the reference run.
    pub nms_window: usize,
    /// `k` of the top-k arrays.
    pub top_k: usize,
    /// Minimum cosine similarity of the reference matches (0 = off).
    pub min_cossim: f32,
    /// Per side: how far the nearest reference score is from flipping a
    /// threshold or NMS decision (absent in older manifests).
    #[serde(default)]
    pub score_decision_margins: BTreeMap<String, Margins>,
    /// Every array by name (`left/logits`, `matches/pairs`, ...).
    pub tensors: BTreeMap<String, TensorEntry>,
}

/// An array read from a fixture.
#[derive(Clone, Debug, PartialEq)]
pub struct Array<T> {
    /// C-order shape.
    pub shape: Vec<usize>,
    /// Values.
    pub data: Vec<T>,
}

/// A fixture folder with its manifest.
#[derive(Clone, Debug)]
pub struct Fixture {
    dir: PathBuf,
    /// The parsed manifest.
    pub manifest: Manifest,
}

/// Environment variable that turns the network-heavy test cases off: `0`
/// skips them, unset or anything else runs them. CI's `aarch64-runtime` step
/// sets `0`, because under qemu-user tract's ARM kernels run hundreds of
/// times slower than natively; `LIFTFEAT_SLOW_TESTS=1 bash .ci/run` runs
/// them there too.
pub const SLOW_TESTS_ENV: &str = "LIFTFEAT_SLOW_TESTS";

/// Whether network-heavy cases run (see [`SLOW_TESTS_ENV`]); when not, says
/// so on stderr, naming the test, so a skipped case is visible in the log.
pub fn slow_tests(test: &str) -> bool {
    let run = std::env::var(SLOW_TESTS_ENV).map_or(true, |v| v != "0");
    if !run {
        eprintln!("{test}: skipped ({SLOW_TESTS_ENV}=0)");
    }
    run
}

/// `tests/data` of this repository.
pub fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data")
}

impl Fixture {
    /// Opens the fixture folder `tests/data/parity/<name>`.
    ///
    /// # Errors
    /// A message if the manifest is missing or malformed.
    pub fn open(name: &str) -> Result<Self, String> {
        let dir = data_dir().join("parity").join(name);
        let path = dir.join("manifest.json");
        let text =
            std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let manifest =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Self { dir, manifest })
    }

    /// The seeded-weights fixture every test can rely on.
    ///
    /// # Panics
    /// If it is missing or malformed (a broken checkout).
    pub fn seeded() -> Self {
        match Self::open("seeded") {
            Ok(f) => f,
            Err(e) => panic!("seeded fixture: {e}"),
        }
    }

    /// Path of the ONNX model.
    pub fn model_path(&self) -> PathBuf {
        self.dir.join(&self.manifest.model.file)
    }

    /// Path of the input image of `side`.
    ///
    /// # Panics
    /// If the manifest has no such side.
    pub fn image_path(&self, side: &str) -> PathBuf {
        match self.manifest.images.get(side) {
            Some(p) => self.dir.join(p),
            None => panic!("no image for side {side}"),
        }
    }

    fn raw(&self, name: &str, dtype: &str) -> (Vec<usize>, Vec<[u8; ELEMENT_BYTES]>) {
        let Some(entry) = self.manifest.tensors.get(name) else {
            panic!("fixture has no tensor {name}");
        };
        assert_eq!(entry.dtype, dtype, "dtype of {name}");
        let path = self.dir.join(&entry.file);
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let count: usize = entry.shape.iter().product();
        assert_eq!(
            bytes.len(),
            count * ELEMENT_BYTES,
            "length of {}",
            path.display()
        );
        let words = bytes
            .chunks_exact(ELEMENT_BYTES)
            .map(|c| [c[0], c[1], c[2], c[3]])
            .collect();
        (entry.shape.clone(), words)
    }

    /// A `float32` array.
    ///
    /// # Panics
    /// If it is missing, of another dtype, or of the wrong length.
    pub fn f32(&self, name: &str) -> Array<f32> {
        let (shape, words) = self.raw(name, "float32");
        Array {
            shape,
            data: words.into_iter().map(f32::from_le_bytes).collect(),
        }
    }

    /// An `int32` array.
    ///
    /// # Panics
    /// As [`Fixture::f32`].
    pub fn i32(&self, name: &str) -> Array<i32> {
        let (shape, words) = self.raw(name, "int32");
        Array {
            shape,
            data: words.into_iter().map(i32::from_le_bytes).collect(),
        }
    }
}

/// Largest absolute difference of two equally long slices.
///
/// # Panics
/// If the lengths differ.
pub fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len(), "lengths differ");
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

/// The network outputs of one side of a fixture, served as a [`Backend`]:
/// post-processing runs on the reference PyTorch tensors, no network involved.
/// It also records how far the preprocessed input is from the fixture's.
#[derive(Clone, Debug)]
pub struct FixtureBackend {
    size: GridSize,
    input: Vec<f32>,
    descriptors: Vec<f32>,
    logits: Vec<f32>,
    normals: Vec<f32>,
    /// Largest |input - fixture input| seen by [`Backend::infer`].
    pub input_diff: f32,
}

impl FixtureBackend {
    /// The outputs of `side` (`left` or `right`) of `fixture`.
    pub fn new(fixture: &Fixture, side: &str) -> Self {
        let p = fixture.manifest.padded_size;
        Self {
            size: GridSize::new(p.height, p.width),
            input: fixture.f32(&format!("{side}/input")).data,
            descriptors: fixture.f32(&format!("{side}/descriptors")).data,
            logits: fixture.f32(&format!("{side}/logits")).data,
            normals: fixture.f32(&format!("{side}/normals")).data,
            input_diff: 0.0,
        }
    }
}

impl Backend for FixtureBackend {
    type Error = liftfeat::Error;

    fn input_size(&self) -> GridSize {
        self.size
    }

    fn infer(&mut self, image: &[f32]) -> Result<NetworkOutputs<'_>, liftfeat::Error> {
        let diff = image
            .iter()
            .zip(&self.input)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        self.input_diff = self.input_diff.max(diff);
        let cells = GridSize::new(self.size.height / CELL, self.size.width / CELL);
        let core = |e: liftfeat_core::error::ShapeError| liftfeat::Error::Core(e.into());
        Ok(NetworkOutputs {
            descriptors: DescriptorMapView::new(&self.descriptors, DESCRIPTOR_DIM, cells)
                .map_err(core)?,
            logits: LogitsView::new(&self.logits, cells).map_err(core)?.into(),
            normals: NormalMapView::new(&self.normals, self.size).map_err(core)?,
        })
    }
}

/// Largest difference of the softmax scores (65 channels per cell, the 64
/// pixel channels compared) of two channel-major `65 x cells` logit tensors.
///
/// # Panics
/// If the lengths differ or are not a multiple of 65.
pub fn score_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len(), "lengths differ");
    let channels = liftfeat_core::KEYPOINT_CHANNELS;
    assert_eq!(a.len() % channels, 0, "not 65 channels");
    let plane = a.len() / channels;
    let softmax = |l: &[f32], cell: usize, out: &mut Vec<f64>| {
        out.clear();
        out.extend((0..channels).map(|c| f64::from(l[c * plane + cell])));
        let max = out.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let sum: f64 = out.iter().map(|v| (v - max).exp()).sum();
        out.iter_mut().for_each(|v| *v = (*v - max).exp() / sum);
    };
    let (mut pa, mut pb) = (Vec::new(), Vec::new());
    let mut worst = 0.0f64;
    for cell in 0..plane {
        softmax(a, cell, &mut pa);
        softmax(b, cell, &mut pb);
        for c in 0..channels - 1 {
            worst = worst.max((pa[c] - pb[c]).abs());
        }
    }
    worst as f32
}
