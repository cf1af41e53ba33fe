//! Detector configuration: threshold, NMS radius, border margin, sub-pixel
//! refinement, output mode.

use crate::error::ConfigError;

/// Detection threshold of the reference extractor.
pub const DEFAULT_THRESHOLD: f32 = 0.1;
/// NMS radius of the reference extractor (a 5x5 window).
pub const DEFAULT_NMS_RADIUS: usize = 2;
/// Number of keypoints the paper's evaluations keep.
pub const REFERENCE_TOP_K: usize = 4096;
/// Largest accepted NMS radius (a 129x129 window). It bounds the scratch
/// buffer, which grows by two ring rows (130 floats per cell column) for
/// every 8 pixels of radius.
pub const MAX_NMS_RADIUS: usize = 64;

/// Border margin, in pixels, that users get by default: keypoints closer than
/// this to the image border are dropped. The network fires on the image
/// border, where the zero padding of its convolutions makes a strong edge;
/// four pixels clear the 3x3 receptive field of the last upsampled layer
/// with a pixel to spare, and match the margin SuperPoint-style detectors
/// remove. The reference extractor keeps every pixel (margin 0).
pub const USER_BORDER: usize = 4;

/// How keypoint positions are refined below a pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SubPixel {
    /// Whole pixels, as the reference extractor returns them.
    Off,
    /// A parabola through the peak and its two neighbours, fitted along each
    /// axis separately over the 3x3 scores around the NMS peak; the offset is
    /// the vertex, within half a pixel of the peak. An axis whose neighbour
    /// lies outside the padded image, or whose three scores are equal, keeps
    /// its whole-pixel position. The score stays the peak pixel's score.
    Quadratic,
}

/// What NMS does with pixels that tie with the maximum of their window.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum PeakTies {
    /// Every pixel equal to its window's maximum is a peak, as in the
    /// reference (its max-pool comparison): two neighbours with the same
    /// score, common where scores saturate near 1.0, are both kept, and
    /// sub-pixel refinement can move them onto one point.
    Keep,
    /// One peak per tie: a pixel is suppressed by an equal one earlier in
    /// row-major order within its window (a strict order on (score, -index)).
    First,
}

/// Which keypoints [`detect`](super::detect) returns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum DetectMode {
    /// Every keypoint above the threshold, row-major (y, then x), exactly as
    /// the reference extractor returns them.
    Parity,
    /// The `k` best keypoints, by score descending, ties by position (row,
    /// then column) ascending: row-major order for whole pixels. Fewer when
    /// fewer pass the threshold.
    TopK(usize),
}

/// Settings of the keypoint detector. [`Default`] is the reference extractor.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct DetectConfig {
    /// A pixel can be a keypoint only if its score is strictly greater than
    /// this. Finite and in `[0, 1)`.
    pub threshold: f32,
    /// Half-size of the NMS window: `(2r + 1) x (2r + 1)` pixels, clipped at
    /// the image border. 0 disables suppression. At most [`MAX_NMS_RADIUS`].
    pub nms_radius: usize,
    /// Keypoints closer than this many pixels to the border of the original
    /// image are dropped (after NMS, so they still suppress their
    /// neighbours). 0 keeps every pixel, as the reference does.
    pub border: usize,
    /// Sub-pixel refinement of each kept peak.
    pub subpixel: SubPixel,
    /// Pixels that tie with their window's maximum.
    pub ties: PeakTies,
    /// Output mode.
    pub mode: DetectMode,
}

impl DetectConfig {
    /// The reference settings: threshold 0.1, 5x5 NMS keeping ties, no
    /// border margin, whole pixels, parity mode.
    pub const fn new() -> Self {
        Self {
            threshold: DEFAULT_THRESHOLD,
            nms_radius: DEFAULT_NMS_RADIUS,
            border: 0,
            subpixel: SubPixel::Off,
            ties: PeakTies::Keep,
            mode: DetectMode::Parity,
        }
    }

    /// The same configuration with another rule for tied peaks.
    pub const fn with_ties(mut self, ties: PeakTies) -> Self {
        self.ties = ties;
        self
    }

    /// The same configuration with another border margin, in pixels.
    pub const fn with_border(mut self, border: usize) -> Self {
        self.border = border;
        self
    }

    /// The same configuration with another sub-pixel refinement.
    pub const fn with_subpixel(mut self, subpixel: SubPixel) -> Self {
        self.subpixel = subpixel;
        self
    }

    /// Radius of the rows the detector keeps in its ring: the NMS window, and
    /// at least the 3x3 neighbourhood that sub-pixel refinement reads.
    pub(super) const fn window_radius(&self) -> usize {
        match self.subpixel {
            SubPixel::Quadratic if self.nms_radius == 0 => 1,
            _ => self.nms_radius,
        }
    }

    /// The same configuration with another threshold.
    pub const fn with_threshold(mut self, threshold: f32) -> Self {
        self.threshold = threshold;
        self
    }

    /// The same configuration with another NMS radius.
    pub const fn with_nms_radius(mut self, nms_radius: usize) -> Self {
        self.nms_radius = nms_radius;
        self
    }

    /// The same configuration with another output mode.
    pub const fn with_mode(mut self, mode: DetectMode) -> Self {
        self.mode = mode;
        self
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`ConfigError`] naming the first field out of range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(self.threshold.is_finite() && self.threshold >= 0.0 && self.threshold < 1.0) {
            return Err(ConfigError {
                field: "DetectConfig::threshold",
                requirement: "finite and in [0, 1)",
            });
        }
        if self.nms_radius > MAX_NMS_RADIUS {
            return Err(ConfigError {
                field: "DetectConfig::nms_radius",
                requirement: "at most MAX_NMS_RADIUS (64)",
            });
        }
        Ok(())
    }
}

impl Default for DetectConfig {
    fn default() -> Self {
        Self::new()
    }
}
