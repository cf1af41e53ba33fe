//! `Extractor` and `Features`: numpy images in, numpy arrays out.

use std::borrow::Cow;
use std::path::PathBuf;
use std::sync::Mutex;

use liftfeat::{
    ExtractConfig, Extractor as Inner, Image, Model, ModelConfig, ModelPrecision, PixelFormat,
    SubPixel, DESCRIPTOR_DIM, NORMAL_CHANNELS,
};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::to_py;

/// Keypoints the default extractor keeps per image.
const DEFAULT_TOP_K: usize = 4096;

/// A LiftFeat extractor: the network and its settings. The network is
/// pinned to one image size and reloaded from memory when the size changes.
/// Calls from several Python threads run one at a time (a lock); use one
/// extractor per thread to run them in parallel.
#[pyclass(module = "liftfeat._liftfeat")]
pub struct Extractor {
    max_pixels: usize,
    state: Mutex<State>,
}

/// What an extraction changes: the network of the last image size.
struct State {
    model: Cow<'static, [u8]>,
    config: ExtractConfig,
    threads: usize,
    current: Option<((usize, usize), Inner)>,
}

/// Keypoints, scores, descriptors and normals of one image.
#[pyclass(module = "liftfeat._liftfeat", frozen)]
pub struct Features {
    pub(crate) inner: liftfeat::Features,
}

#[pymethods]
impl Extractor {
    /// `model`: an ONNX path (None: the built-in model). `precision`:
    /// "fp32" or "int8", the built-in quantised model. `top_k`:
    /// keypoints kept, best first (0: every keypoint, the reference
    /// pipeline: whole pixels, border included). `border`: pixels of margin
    /// (None: 4, or 0 with top_k=0). `subpixel`: refine positions (ignored
    /// with top_k=0).
    #[new]
    #[pyo3(signature = (model=None, precision="fp32", top_k=DEFAULT_TOP_K, threshold=liftfeat::DEFAULT_THRESHOLD, border=None, subpixel=true, threads=1, max_pixels=liftfeat::DEFAULT_MAX_PIXELS))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: Option<PathBuf>,
        precision: &str,
        top_k: usize,
        threshold: f32,
        border: Option<usize>,
        subpixel: bool,
        threads: usize,
        max_pixels: usize,
    ) -> PyResult<Self> {
        let precision: ModelPrecision = precision
            .parse()
            .map_err(|e: liftfeat::UnknownPrecision| PyValueError::new_err(e.to_string()))?;
        if threads == 0 {
            return Err(PyValueError::new_err("threads must be at least 1"));
        }
        let bytes: Cow<'static, [u8]> = match model {
            None => Cow::Borrowed(liftfeat::embedded_model(precision).map_err(to_py)?),
            Some(_) if precision != ModelPrecision::Fp32 => {
                return Err(PyValueError::new_err(
                    "precision chooses between the built-in models: leave it \"fp32\" with \
                     model=PATH (the file is run as it is)",
                ))
            }
            Some(path) => {
                let bytes = liftfeat::model::integrity::read_verified(&path).map_err(to_py)?;
                liftfeat::model::checkpoint::refuse_checkpoint(&path.display().to_string(), &bytes)
                    .map_err(to_py)?;
                Cow::Owned(bytes)
            }
        };
        let config = if top_k == 0 {
            ExtractConfig::reference().with_top_k(None)
        } else {
            let refine = if subpixel {
                SubPixel::Quadratic
            } else {
                SubPixel::Off
            };
            ExtractConfig::new()
                .with_top_k(Some(top_k))
                .with_border(border.unwrap_or(liftfeat::USER_BORDER))
                .with_subpixel(refine)
        }
        .with_threshold(threshold)
        .with_max_pixels(max_pixels);
        config.validate().map_err(to_py)?;
        Ok(Self {
            max_pixels: config.max_pixels,
            state: Mutex::new(State {
                model: bytes,
                config,
                threads,
                current: None,
            }),
        })
    }

    /// Features of a uint8 image: H x W (gray), H x W x 3 (RGB or BGR) or
    /// H x W x 4 (alpha ignored).
    fn extract(&self, py: Python<'_>, image: PyReadonlyArrayDyn<'_, u8>) -> PyResult<Features> {
        let shape = image.shape().to_vec();
        let (height, width, format) = match shape.as_slice() {
            [h, w] => (*h, *w, PixelFormat::Gray8),
            [h, w, 3] => (*h, *w, PixelFormat::Rgb8),
            [h, w, 4] => (*h, *w, PixelFormat::Rgba8),
            _ => {
                return Err(PyValueError::new_err(format!(
                    "image must be H x W, H x W x 3 or H x W x 4 uint8, got shape {shape:?}"
                )))
            }
        };
        let pixels: Vec<u8> = image.as_array().iter().copied().collect();
        let image = Image::from_raw(pixels, width, height, format).map_err(to_py)?;
        let features = py.allow_threads(|| self.run(&image)).map_err(to_py)?;
        Ok(Features { inner: features })
    }

    /// Features of an image file (PNG, JPEG, PNM); a truncated file is an error.
    fn extract_file(&self, py: Python<'_>, path: PathBuf) -> PyResult<Features> {
        let features = py
            .allow_threads(|| Image::open(&path, self.max_pixels).and_then(|img| self.run(&img)))
            .map_err(to_py)?;
        Ok(Features { inner: features })
    }

    /// A new extractor with the same model and settings (its network is
    /// loaded on its first image), for another thread.
    fn clone(&self) -> PyResult<Self> {
        let state = self.state.lock().map_err(|_| {
            to_py(liftfeat::Error::Inference(
                "an earlier call panicked".into(),
            ))
        })?;
        Ok(Self {
            max_pixels: self.max_pixels,
            state: Mutex::new(State {
                model: state.model.clone(),
                config: state.config,
                threads: state.threads,
                current: None,
            }),
        })
    }
}

impl Extractor {
    /// Extracts from `image` under the lock.
    fn run(&self, image: &Image) -> liftfeat::Result<liftfeat::Features> {
        let mut state = self
            .state
            .lock()
            .map_err(|_| liftfeat::Error::Inference("an earlier call panicked".into()))?;
        state.run(image)
    }
}

impl State {
    /// Extracts from `image`, reloading the network for a new size.
    fn run(&mut self, image: &Image) -> liftfeat::Result<liftfeat::Features> {
        let size = (image.width(), image.height());
        if !matches!(&self.current, Some((s, _)) if *s == size) {
            self.current = None;
            let config = ModelConfig::for_image(size.0, size.1).with_threads(self.threads);
            let model = Model::from_bytes(&self.model, config)?;
            self.current = Some((size, Inner::new(model, self.config)?));
        }
        match &mut self.current {
            Some((_, ex)) => ex.extract(image),
            None => Err(liftfeat::Error::Inference(
                "no extractor after loading".into(),
            )),
        }
    }
}

#[pymethods]
impl Features {
    /// (N, 2) float32: x, y in pixels of the image.
    #[getter]
    fn keypoints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let flat: Vec<f32> = self
            .inner
            .keypoints()
            .iter()
            .flat_map(|k| [k.x, k.y])
            .collect();
        flat_to_array(py, flat, 2)
    }

    /// (N,) float32 detector scores.
    #[getter]
    fn scores<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        let s: Vec<f32> = self.inner.keypoints().iter().map(|k| k.score).collect();
        PyArray1::from_vec(py, s)
    }

    /// (N, 64) float32 unit descriptors.
    #[getter]
    fn descriptors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        flat_to_array(py, self.inner.descriptors().to_vec(), DESCRIPTOR_DIM)
    }

    /// (N, 3) float32 unit surface normals.
    #[getter]
    fn normals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        flat_to_array(py, self.inner.normals().to_vec(), NORMAL_CHANNELS)
    }

    /// (width, height) of the image, in pixels.
    #[getter]
    fn image_size(&self) -> (usize, usize) {
        let size = self.inner.image_size();
        (size.width, size.height)
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __repr__(&self) -> String {
        let size = self.inner.image_size();
        format!(
            "Features({} keypoints, image {}x{})",
            self.inner.len(),
            size.width,
            size.height
        )
    }
}

/// Row-major `flat` as a (len / dim, dim) array (an empty (0, dim) array
/// for none).
pub(crate) fn flat_to_array<T: numpy::Element>(
    py: Python<'_>,
    flat: Vec<T>,
    dim: usize,
) -> PyResult<Bound<'_, PyArray2<T>>> {
    let rows = flat.len() / dim;
    numpy::PyArray1::from_vec(py, flat)
        .reshape([rows, dim])
        .map_err(|e| PyValueError::new_err(e.to_string()))
}
