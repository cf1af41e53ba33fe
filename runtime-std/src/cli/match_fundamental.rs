//! `liftfeat match --fundamental`: the epipolar geometry of the matches (any
//! two views of a still scene, stereo included), for the summary, the
//! picture's inlier colours and the JSON.

use liftfeat::geometry::{self, Mat3, RobustConfig};
use liftfeat::{Features, Matches};
use serde::Serialize;

use super::trust;

/// Inlier threshold on the Sampson distance, in pixels: the essential
/// matrix's threshold of the evaluation, for keypoints that are accurate to
/// about a pixel.
pub(super) const FUNDAMENTAL_THRESHOLD_PX: f64 = 1.0;

/// The fundamental matrix estimated from a match set.
#[derive(Serialize, Debug)]
pub struct FundamentalReport {
    /// `[x_b, y_b, 1] F [x_a, y_a, 1]^T = 0`; `None` when no estimate was found.
    f: Option<Mat3>,
    /// `inliers[k]`: match `k` is within the threshold of its epipolar line.
    inliers: Vec<bool>,
    /// The Sampson-distance threshold, in pixels.
    threshold_px: f64,
    /// Whether the estimate passes the trust thresholds
    /// ([`trust::MIN_TRUSTED_INLIERS`], [`trust::MIN_TRUSTED_INLIER_RATIO`]).
    reliable: bool,
    /// Why there is no estimate, or why it is unreliable.
    note: Option<String>,
}

impl FundamentalReport {
    /// `inliers[k]`: match `k` is an inlier, when there is an estimate.
    pub fn inliers(&self) -> Option<&[bool]> {
        self.f.as_ref().map(|_| self.inliers.as_slice())
    }

    /// One summary line.
    pub fn summary(&self) -> String {
        let mut text = match &self.f {
            None => "fundamental matrix: not estimated".to_owned(),
            Some(_) => format!(
                "fundamental matrix: {} of {} matches are inliers (within {} px of their \
                 epipolar lines)",
                self.inliers.iter().filter(|&&i| i).count(),
                self.inliers.len(),
                self.threshold_px
            ),
        };
        if let Some(note) = &self.note {
            text.push_str(&format!(" ({note})"));
        }
        text
    }
}

/// Estimates the fundamental matrix of `matches` (RANSAC with MSAC scoring
/// over 8-point samples). A failure is reported in the result, not as an
/// error, so that the matches are still printed and written.
pub fn estimate(fa: &Features, fb: &Features, matches: &Matches) -> FundamentalReport {
    let (p0, p1) = geometry::matched_points(fa, fb, matches);
    let robust = RobustConfig::homography().with_threshold_px(FUNDAMENTAL_THRESHOLD_PX);
    let mut report = FundamentalReport {
        f: None,
        inliers: vec![false; p0.len()],
        threshold_px: FUNDAMENTAL_THRESHOLD_PX,
        reliable: false,
        note: None,
    };
    match geometry::estimate_fundamental(&p0, &p1, &robust) {
        Ok(est) => {
            let count = est.inliers.iter().filter(|&&i| i).count();
            report.note = trust::unreliable_note("fundamental matrix", count, p0.len());
            report.reliable = report.note.is_none();
            report.f = Some(est.f);
            report.inliers = est.inliers;
        }
        Err(err) => report.note = Some(err.to_string()),
    }
    report
}
