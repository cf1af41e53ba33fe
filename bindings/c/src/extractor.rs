//! The extractor handle: a model and its settings, run on gray pixels or
//! on an image file.

use std::borrow::Cow;
use std::ffi::{c_char, CStr};
use std::path::PathBuf;

use liftfeat::{
    ExtractConfig, Extractor, Image, ImageView, Model, ModelConfig, ModelPrecision, PixelFormat,
};

use crate::error::{guard, Failure, LiftfeatStatus};
use crate::features::LiftfeatFeatures;

/// Settings of a [`LiftfeatExtractor`]. Start from
/// [`liftfeat_extractor_options_default`] and change what you need.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct LiftfeatExtractorOptions {
    /// Path of an ONNX model (NUL-terminated UTF-8), or null for the trained
    /// model compiled into the library.
    pub model_path: *const c_char,
    /// Keypoints kept per image, best first, with sub-pixel positions and
    /// none within 4 px of the border; 0 runs the reference pipeline: every
    /// keypoint above the threshold in row-major order, whole pixels, border
    /// included (as the CLI's `--top-k 0` and Python's `top_k=0`).
    pub top_k: usize,
    /// A pixel is a keypoint only if its score is strictly above this; in `[0, 1)`.
    pub threshold: f32,
    /// Threads for the network (1: the calling thread only).
    pub threads: usize,
    /// Largest accepted image, in pixels.
    pub max_pixels: usize,
    /// Weights of the embedded model: [`LIFTFEAT_PRECISION_FP32`] or
    /// [`LIFTFEAT_PRECISION_INT8`]; must be fp32 with `model_path`.
    pub precision: u32,
}

/// [`LiftfeatExtractorOptions::precision`]: the fp32 model (the default).
pub const LIFTFEAT_PRECISION_FP32: u32 = 0;
/// [`LiftfeatExtractorOptions::precision`]: the int8 quantised model.
pub const LIFTFEAT_PRECISION_INT8: u32 = 1;

/// Keypoints the default options keep per image.
const DEFAULT_TOP_K: usize = 4096;

/// The default options: the embedded model, the 4096 best keypoints,
/// threshold 0.1, one thread, the library's image size limit.
#[no_mangle]
pub extern "C" fn liftfeat_extractor_options_default() -> LiftfeatExtractorOptions {
    LiftfeatExtractorOptions {
        model_path: std::ptr::null(),
        top_k: DEFAULT_TOP_K,
        threshold: liftfeat::DEFAULT_THRESHOLD,
        threads: 1,
        max_pixels: liftfeat::DEFAULT_MAX_PIXELS,
        precision: LIFTFEAT_PRECISION_FP32,
    }
}

/// A LiftFeat extractor. Opaque: create with [`liftfeat_extractor_new`],
/// free with [`liftfeat_extractor_free`].
///
/// The network is pinned to one input size; the handle reloads it (from
/// memory) when an image of another size arrives, so a stream of frames of
/// one size pays the load once.
pub struct LiftfeatExtractor {
    model: Cow<'static, [u8]>,
    config: ExtractConfig,
    threads: usize,
    /// The extractor for the last image size, with that size.
    current: Option<((usize, usize), Extractor)>,
}

impl LiftfeatExtractor {
    /// The extractor for `width x height`, loaded when the size changes.
    fn for_size(&mut self, width: usize, height: usize) -> Result<&mut Extractor, Failure> {
        let stale = !matches!(&self.current, Some((size, _)) if *size == (width, height));
        if stale {
            self.current = None;
            let config = ModelConfig::for_image(width, height).with_threads(self.threads);
            let model = Model::from_bytes(&self.model, config)?;
            let extractor = Extractor::new(model, self.config)?;
            self.current = Some(((width, height), extractor));
        }
        match &mut self.current {
            Some((_, extractor)) => Ok(extractor),
            None => Err(Failure::new(
                LiftfeatStatus::Internal,
                "internal error: no extractor after loading",
            )),
        }
    }

    /// Extracts from `image` and hands the features to the caller.
    fn run(
        &mut self,
        view: &ImageView<'_>,
        out: *mut *mut LiftfeatFeatures,
    ) -> Result<(), Failure> {
        let features = self.for_size(view.width(), view.height())?.extract(view)?;
        // SAFETY: the caller checked `out` for null before decoding.
        unsafe { *out = Box::into_raw(Box::new(LiftfeatFeatures(features))) };
        Ok(())
    }
}

/// Reads a NUL-terminated UTF-8 string argument named `what`.
///
/// # Safety
/// `ptr` is null or points to a NUL-terminated string.
pub(crate) unsafe fn utf8_arg<'a>(ptr: *const c_char, what: &str) -> Result<&'a str, Failure> {
    if ptr.is_null() {
        return Err(Failure::argument(format!("{what} is null")));
    }
    // SAFETY: non-null and NUL-terminated by the caller's contract.
    let s = unsafe { CStr::from_ptr(ptr) };
    s.to_str()
        .map_err(|_| Failure::argument(format!("{what} is not valid UTF-8")))
}

/// Fails when an output pointer is null.
pub(crate) fn check_out<T>(out: *mut T, what: &str) -> Result<(), Failure> {
    if out.is_null() {
        return Err(Failure::argument(format!("{what} is null")));
    }
    Ok(())
}

/// Creates an extractor. `options` may be null for the defaults. On success
/// `*out` holds the new handle; free it with [`liftfeat_extractor_free`].
///
/// # Safety
/// `options` is null or points to valid options whose `model_path` is null
/// or NUL-terminated; `out` points to writable storage for a pointer.
#[no_mangle]
pub unsafe extern "C" fn liftfeat_extractor_new(
    options: *const LiftfeatExtractorOptions,
    out: *mut *mut LiftfeatExtractor,
) -> LiftfeatStatus {
    guard(|| {
        check_out(out, "out")?;
        let o = if options.is_null() {
            liftfeat_extractor_options_default()
        } else {
            // SAFETY: non-null and valid by the caller's contract.
            unsafe { *options }
        };
        let precision = match o.precision {
            LIFTFEAT_PRECISION_FP32 => ModelPrecision::Fp32,
            LIFTFEAT_PRECISION_INT8 => ModelPrecision::Int8,
            other => {
                return Err(Failure::argument(format!(
                    "precision {other}: expected LIFTFEAT_PRECISION_FP32 (0) or \
                     LIFTFEAT_PRECISION_INT8 (1)"
                )))
            }
        };
        let model: Cow<'static, [u8]> = if o.model_path.is_null() {
            Cow::Borrowed(liftfeat::embedded_model(precision)?)
        } else if precision != ModelPrecision::Fp32 {
            return Err(Failure::argument(
                "precision chooses between the embedded models: leave it \
                 LIFTFEAT_PRECISION_FP32 with model_path (the file is run as it is)",
            ));
        } else {
            // SAFETY: NUL-terminated by the caller's contract.
            let path = PathBuf::from(unsafe { utf8_arg(o.model_path, "model_path") }?);
            let bytes = liftfeat::model::integrity::read_verified(&path)?;
            liftfeat::model::checkpoint::refuse_checkpoint(&path.display().to_string(), &bytes)?;
            Cow::Owned(bytes)
        };
        let base = if o.top_k == 0 {
            ExtractConfig::reference()
        } else {
            ExtractConfig::new().with_top_k(Some(o.top_k))
        };
        let config = base
            .with_threshold(o.threshold)
            .with_max_pixels(o.max_pixels);
        config.validate()?;
        if o.threads == 0 {
            return Err(Failure::argument("threads must be at least 1"));
        }
        let handle = LiftfeatExtractor {
            model,
            config,
            threads: o.threads,
            current: None,
        };
        // SAFETY: checked non-null above.
        unsafe { *out = Box::into_raw(Box::new(handle)) };
        Ok(())
    })
}

/// Frees an extractor made by [`liftfeat_extractor_new`]; null is ignored.
///
/// # Safety
/// `extractor` is null or a handle from [`liftfeat_extractor_new`] not yet freed.
#[no_mangle]
pub unsafe extern "C" fn liftfeat_extractor_free(extractor: *mut LiftfeatExtractor) {
    if !extractor.is_null() {
        // SAFETY: a live handle from `Box::into_raw`, by the caller's contract.
        drop(unsafe { Box::from_raw(extractor) });
    }
}

/// Extracts features from 8-bit gray pixels: `height` rows of `width` bytes,
/// row `r` starting at byte `r * stride` (`stride >= width`). On success
/// `*out` holds new features; free them with `liftfeat_features_free`.
///
/// # Safety
/// `extractor` is a live handle; `pixels` points to at least
/// `stride * (height - 1) + width` readable bytes; `out` is writable.
#[no_mangle]
pub unsafe extern "C" fn liftfeat_extract_gray(
    extractor: *mut LiftfeatExtractor,
    pixels: *const u8,
    width: usize,
    height: usize,
    stride: usize,
    out: *mut *mut LiftfeatFeatures,
) -> LiftfeatStatus {
    guard(|| {
        check_out(out, "out")?;
        // SAFETY: a live handle by the caller's contract, or null (checked).
        let ex = unsafe { extractor.as_mut() }.ok_or(Failure::argument("extractor is null"))?;
        if pixels.is_null() {
            return Err(Failure::argument("pixels is null"));
        }
        if width == 0 || height == 0 {
            return Err(Failure::argument(format!(
                "the image is {width}x{height}: both sides must be at least 1"
            )));
        }
        if stride < width {
            return Err(Failure::argument(format!(
                "stride {stride} is shorter than a row of {width} pixels"
            )));
        }
        let len = stride
            .checked_mul(height - 1)
            .and_then(|n| n.checked_add(width))
            .ok_or(Failure::argument("the image size overflows"))?;
        // SAFETY: `len` readable bytes at `pixels`, by the caller's contract.
        let data = unsafe { std::slice::from_raw_parts(pixels, len) };
        let view = ImageView::new(data, width, height, stride, PixelFormat::Gray8)?;
        ex.run(&view, out)
    })
}

/// Extracts features from an image file (PNG, JPEG or PNM), decoded with
/// the library's size limit; a truncated or corrupt file is an error. On
/// success `*out` holds new features; free them with `liftfeat_features_free`.
///
/// # Safety
/// `extractor` is a live handle; `path` is NUL-terminated; `out` is writable.
#[no_mangle]
pub unsafe extern "C" fn liftfeat_extract_file(
    extractor: *mut LiftfeatExtractor,
    path: *const c_char,
    out: *mut *mut LiftfeatFeatures,
) -> LiftfeatStatus {
    guard(|| {
        check_out(out, "out")?;
        // SAFETY: a live handle by the caller's contract, or null (checked).
        let ex = unsafe { extractor.as_mut() }.ok_or(Failure::argument("extractor is null"))?;
        // SAFETY: NUL-terminated by the caller's contract.
        let path = unsafe { utf8_arg(path, "path") }?;
        let image = Image::open(path, ex.config.max_pixels)?;
        ex.run(&image.view(), out)
    })
}
