//! [`Extractor`]: image in, [`Features`] out, over any [`Backend`].

use std::time::{Duration, Instant};

use liftfeat_core::backend::Backend;
use liftfeat_core::detect::{
    DetectConfig, DetectMode, PeakTies, SubPixel, DEFAULT_NMS_RADIUS, DEFAULT_THRESHOLD,
    USER_BORDER,
};
use liftfeat_core::sample::Interpolation;
use liftfeat_core::view::GridSize;

use crate::error::{Error, Result};
use crate::features::{EmptyReason, Features};
use crate::image::{check_size, DEFAULT_MAX_PIXELS};
use crate::image_view::ImageView;
use crate::model::Model;
use crate::postprocess::PostProcessor;
use crate::preprocess::{Preprocessor, ResizeMode};
use crate::to_view::ToImageView;

/// Smallest image side, in pixels, that the network is run on: one network
/// cell. Smaller images give no keypoints ([`EmptyReason::TooSmall`]).
pub const MIN_IMAGE_SIDE: usize = liftfeat_core::CELL;

/// Whether the `valid` top-left part of the network input (row stride
/// `stride`) holds one value only.
fn is_uniform(input: &[f32], valid: GridSize, stride: usize) -> bool {
    let Some(&first) = input.first() else {
        return true;
    };
    input
        .chunks(stride.max(1))
        .take(valid.height)
        .all(|row| row.iter().take(valid.width).all(|&v| v == first))
}

/// Settings of an [`Extractor`].
///
/// [`Default`] ([`ExtractConfig::new`]) is the reference extractor with three
/// improvements for users: keypoints within [`USER_BORDER`] pixels of the
/// image border are dropped, positions are refined below a pixel
/// ([`SubPixel::Quadratic`]), and a plateau of equal scores gives one
/// keypoint, not one per pixel ([`PeakTies::First`]). [`ExtractConfig::reference`] is the authors'
/// pipeline exactly (parity mode: every keypoint above 0.1 after a 5x5 NMS,
/// whole pixels, bicubic sampling).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct ExtractConfig {
    /// A pixel is a keypoint only if its score is strictly above this; in `[0, 1)`.
    pub threshold: f32,
    /// Half-size of the NMS window (2 = 5x5).
    pub nms_radius: usize,
    /// `Some(k)`: the k best keypoints by score; `None`: all (parity mode).
    ///
    /// Capacity: with `Some(k)` a frame keeps at most `k` keypoints, and
    /// [`Features::detected`] says how many passed before the cut
    /// ([`Features::truncated`]). With `None` every keypoint is kept; their
    /// number is bounded by the image (fewer than `1 / threshold + 1` per
    /// 8 x 8 cell, at most 64), and the buffers are sized for that bound.
    pub top_k: Option<usize>,
    /// Keypoints closer than this many pixels to the image border are
    /// dropped (0: none, as the reference).
    pub border: usize,
    /// Sub-pixel refinement of keypoint positions (descriptors and normals
    /// are sampled at the refined positions).
    pub subpixel: SubPixel,
    /// Pixels that tie with the maximum of their NMS window: all kept (the
    /// reference) or one per tie.
    pub ties: PeakTies,
    /// Interpolation of descriptors and normals at keypoints.
    pub interpolation: Interpolation,
    /// How an image is brought to the model input size.
    pub resize: ResizeMode,
    /// Largest accepted image, in pixels.
    pub max_pixels: usize,
}

impl Default for ExtractConfig {
    fn default() -> Self {
        Self::new()
    }
}

impl ExtractConfig {
    /// The settings for users: the reference with a [`USER_BORDER`] margin,
    /// sub-pixel refinement and one keypoint per tie (see the type's
    /// documentation).
    pub const fn new() -> Self {
        Self::reference()
            .with_border(USER_BORDER)
            .with_subpixel(SubPixel::Quadratic)
            .with_ties(PeakTies::First)
    }

    /// The authors' pipeline exactly: every keypoint above 0.1 after a 5x5
    /// NMS, whole pixels, no border margin, bicubic sampling, the image
    /// padded to the network's multiple of 32.
    pub const fn reference() -> Self {
        Self {
            threshold: DEFAULT_THRESHOLD,
            nms_radius: DEFAULT_NMS_RADIUS,
            top_k: None,
            border: 0,
            subpixel: SubPixel::Off,
            ties: PeakTies::Keep,
            interpolation: Interpolation::Bicubic,
            resize: ResizeMode::Pad,
            max_pixels: DEFAULT_MAX_PIXELS,
        }
    }

    /// Sets the border margin in pixels (0: keep keypoints on the border).
    pub const fn with_border(mut self, border: usize) -> Self {
        self.border = border;
        self
    }

    /// Sets the sub-pixel refinement.
    pub const fn with_subpixel(mut self, subpixel: SubPixel) -> Self {
        self.subpixel = subpixel;
        self
    }

    /// Sets the rule for tied NMS peaks.
    pub const fn with_ties(mut self, ties: PeakTies) -> Self {
        self.ties = ties;
        self
    }

    /// Sets the detection threshold.
    pub const fn with_threshold(mut self, threshold: f32) -> Self {
        self.threshold = threshold;
        self
    }

    /// Sets the NMS radius (window `2r + 1` pixels square).
    pub const fn with_nms_radius(mut self, nms_radius: usize) -> Self {
        self.nms_radius = nms_radius;
        self
    }

    /// Keeps the `k` best keypoints (`None`: all of them).
    pub const fn with_top_k(mut self, top_k: Option<usize>) -> Self {
        self.top_k = top_k;
        self
    }

    /// Sets the resize mode.
    pub const fn with_resize(mut self, resize: ResizeMode) -> Self {
        self.resize = resize;
        self
    }

    /// Sets the image size limit in pixels.
    pub const fn with_max_pixels(mut self, max_pixels: usize) -> Self {
        self.max_pixels = max_pixels;
        self
    }

    /// Sets the interpolation of descriptors and normals.
    pub const fn with_interpolation(mut self, interpolation: Interpolation) -> Self {
        self.interpolation = interpolation;
        self
    }

    /// The detector configuration of `liftfeat-core`.
    pub(crate) fn detect(&self) -> DetectConfig {
        let mode = match self.top_k {
            Some(k) => DetectMode::TopK(k),
            None => DetectMode::Parity,
        };
        DetectConfig::new()
            .with_threshold(self.threshold)
            .with_nms_radius(self.nms_radius)
            .with_border(self.border)
            .with_subpixel(self.subpixel)
            .with_ties(self.ties)
            .with_mode(mode)
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::Config`] naming the first field out of range.
    pub fn validate(&self) -> Result<()> {
        self.detect().validate()?;
        if self.max_pixels == 0 {
            return Err(Error::Config {
                field: "ExtractConfig::max_pixels",
                requirement: "at least 1",
            });
        }
        if self.top_k == Some(0) {
            return Err(Error::Config {
                field: "ExtractConfig::top_k",
                requirement: "at least 1 (or None)",
            });
        }
        Ok(())
    }
}

/// Time spent in each stage of one extraction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StageTimings {
    /// Gray conversion, padding, resizing.
    pub preprocess: Duration,
    /// The network.
    pub network: Duration,
    /// Keypoint decoding: softmax, NMS, threshold, top-k.
    pub decode: Duration,
    /// Descriptor and normal sampling, int8 quantization.
    pub sampling: Duration,
}

/// Runs the whole pipeline on one image at a time.
///
/// Owns its backend (a [`Model`] by default) and every buffer; after the
/// first frame at a given size, [`Extractor::extract_into`] allocates nothing
/// outside the backend. One extractor per thread (see [`Model::fork`]).
#[derive(Debug)]
pub struct Extractor<B = Model> {
    backend: B,
    config: ExtractConfig,
    detect: DetectConfig,
    pre: Preprocessor,
    post: PostProcessor,
    input: Vec<f32>,
}

impl<B> Extractor<B>
where
    B: Backend,
    Error: From<B::Error>,
{
    /// An extractor over `backend` with `config`.
    ///
    /// # Errors
    /// [`Error::Config`] if `config` is invalid.
    pub fn new(backend: B, config: ExtractConfig) -> Result<Self> {
        config.validate()?;
        let size = backend.input_size();
        Ok(Self {
            detect: config.detect(),
            backend,
            config,
            pre: Preprocessor::new(),
            post: PostProcessor::default(),
            input: vec![0.0; size.area().unwrap_or(0)],
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ExtractConfig {
        &self.config
    }

    /// The backend.
    pub fn backend(&self) -> &B {
        &self.backend
    }

    /// Gives the backend back.
    pub fn into_backend(self) -> B {
        self.backend
    }

    /// Extracts the features of `image` into a new [`Features`].
    ///
    /// # Errors
    /// As [`Extractor::extract_into`].
    pub fn extract<I: ToImageView + ?Sized>(&mut self, image: &I) -> Result<Features> {
        let mut out = Features::new();
        self.extract_into(&image.to_view()?, &mut out)?;
        Ok(out)
    }

    /// Extracts the features of `image` into `out`, reusing its buffers.
    ///
    /// # Errors
    /// [`Error::ImageTooLarge`] above [`ExtractConfig::max_pixels`],
    /// [`Error::ImageDoesNotFit`] for an image larger than the model input
    /// in [`ResizeMode::Pad`], the backend's errors (for [`Model`]: a failed
    /// or non-finite inference), and [`Error::Core`] if post-processing
    /// rejects the outputs.
    pub fn extract_into(
        &mut self,
        image: &ImageView<'_>,
        out: &mut Features,
    ) -> Result<StageTimings> {
        let t0 = Instant::now();
        check_size(image.width(), image.height(), self.config.max_pixels)?;
        let input = self.backend.input_size();
        self.input.resize(input.area().unwrap_or(0), 0.0);
        out.clear(GridSize::new(image.height(), image.width()));
        if image.width() < MIN_IMAGE_SIDE || image.height() < MIN_IMAGE_SIDE {
            out.empty = Some(EmptyReason::TooSmall);
            return Ok(StageTimings {
                preprocess: t0.elapsed(),
                ..StageTimings::default()
            });
        }
        let placement = self
            .pre
            .run(image, input, self.config.resize, &mut self.input)?;
        if is_uniform(&self.input, placement.valid, input.width) {
            out.empty = Some(EmptyReason::UniformImage);
            return Ok(StageTimings {
                preprocess: t0.elapsed(),
                ..StageTimings::default()
            });
        }
        let t1 = Instant::now();
        let outputs = self.backend.infer(&self.input)?;
        let t2 = Instant::now();
        let post = self.post.run(
            &outputs,
            input,
            &placement,
            &self.detect,
            self.config.interpolation,
            out,
        )?;
        Ok(StageTimings {
            preprocess: t1 - t0,
            network: t2 - t1,
            decode: post.decode,
            sampling: post.sampling,
        })
    }
}
