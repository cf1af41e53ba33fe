//! [`RobustConfig`]: the settings of the robust consensus.

use crate::error::{Error, Result};

/// Reprojection threshold of [`RobustConfig::homography`], in pixels.
pub const HOMOGRAPHY_THRESHOLD_PX: f64 = 3.0;
/// Confidence of [`RobustConfig::homography`].
pub const HOMOGRAPHY_CONFIDENCE: f64 = 0.999;
/// Epipolar (Sampson) threshold of [`RobustConfig::essential`], in pixels.
pub const ESSENTIAL_THRESHOLD_PX: f64 = 1.0;
/// Confidence of [`RobustConfig::essential`].
pub const ESSENTIAL_CONFIDENCE: f64 = 0.99999;
/// Iteration cap of both presets.
pub const DEFAULT_MAX_ITERATIONS: usize = 10_000;
/// Seed of both presets.
pub const DEFAULT_SEED: u64 = 0;

/// How the consensus scores a model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Scoring {
    /// MSAC: each pair costs `min(r^2, threshold^2)`; local optimisation
    /// refits to the pairs within the threshold.
    #[default]
    Msac,
    /// MAGSAC++ (Barath et al., 2020): the noise scale is marginalised up to
    /// `sigma_max = threshold`, pairs cost a loss that fades out by
    /// 3.64 `sigma_max`, and local optimisation is least squares weighted
    /// by each pair's likelihood. Less sensitive to the threshold than MSAC.
    /// The essential matrix only.
    MagsacPlusPlus,
}

/// Settings of a robust estimation.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct RobustConfig {
    /// Inlier threshold in pixels: the transfer error in image 1 for a
    /// homography, the Sampson distance for essential and fundamental
    /// matrices (for the essential matrix it is divided by the mean focal
    /// length of the two cameras).
    pub threshold_px: f64,
    /// Probability that the returned model was found from an all-inlier
    /// sample; sets the adaptive iteration count. In `(0, 1)`.
    pub confidence: f64,
    /// The most minimal samples drawn.
    pub max_iterations: usize,
    /// Seed of the sampler: the same inputs and seed give the same result.
    pub seed: u64,
    /// How models are scored. The inlier masks (and the adaptive iteration
    /// count) always use [`Self::threshold_px`].
    pub scoring: Scoring,
}

impl RobustConfig {
    /// The homography settings shared with the peers: 3 px, 0.999, 10,000 iterations, seed 0.
    pub const fn homography() -> Self {
        Self {
            threshold_px: HOMOGRAPHY_THRESHOLD_PX,
            confidence: HOMOGRAPHY_CONFIDENCE,
            max_iterations: DEFAULT_MAX_ITERATIONS,
            seed: DEFAULT_SEED,
            scoring: Scoring::Msac,
        }
    }

    /// The essential-matrix settings shared with the peers: 1 px, 0.99999,
    /// 10,000 iterations, seed 0.
    pub const fn essential() -> Self {
        Self {
            threshold_px: ESSENTIAL_THRESHOLD_PX,
            confidence: ESSENTIAL_CONFIDENCE,
            max_iterations: DEFAULT_MAX_ITERATIONS,
            seed: DEFAULT_SEED,
            scoring: Scoring::Msac,
        }
    }

    /// Sets the inlier threshold in pixels.
    pub const fn with_threshold_px(mut self, threshold_px: f64) -> Self {
        self.threshold_px = threshold_px;
        self
    }

    /// Sets the confidence.
    pub const fn with_confidence(mut self, confidence: f64) -> Self {
        self.confidence = confidence;
        self
    }

    /// Sets the iteration cap.
    pub const fn with_max_iterations(mut self, max_iterations: usize) -> Self {
        self.max_iterations = max_iterations;
        self
    }

    /// Sets the scoring.
    pub const fn with_scoring(mut self, scoring: Scoring) -> Self {
        self.scoring = scoring;
        self
    }

    /// Sets the sampler seed.
    pub const fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// [`Self::validate`], and that the scoring is MSAC: the estimators
    /// other than the essential matrix have no MAGSAC++ refit.
    pub(crate) fn validate_msac(&self, estimator: &'static str) -> Result<()> {
        self.validate()?;
        if self.scoring != Scoring::Msac {
            return Err(Error::Config {
                field: "RobustConfig::scoring",
                requirement: estimator,
            });
        }
        Ok(())
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::Config`] if the threshold is not a positive finite number,
    /// the confidence is not in `(0, 1)` or the iteration cap is zero.
    pub fn validate(&self) -> Result<()> {
        if !(self.threshold_px.is_finite() && self.threshold_px > 0.0) {
            return Err(Error::Config {
                field: "RobustConfig::threshold_px",
                requirement: "a positive finite number of pixels",
            });
        }
        if !(self.confidence > 0.0 && self.confidence < 1.0) {
            return Err(Error::Config {
                field: "RobustConfig::confidence",
                requirement: "in the open interval (0, 1)",
            });
        }
        if self.max_iterations == 0 {
            return Err(Error::Config {
                field: "RobustConfig::max_iterations",
                requirement: "at least 1",
            });
        }
        Ok(())
    }
}

impl Default for RobustConfig {
    /// [`RobustConfig::homography`].
    fn default() -> Self {
        Self::homography()
    }
}
