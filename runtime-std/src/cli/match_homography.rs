//! `liftfeat match --homography [--align]`: the homography of the matches,
//! optionally refined by guided patch alignment, for the summary and JSON.

use liftfeat::geometry::{self, AlignConfig, Mat3, RobustConfig};
use liftfeat::{Features, ImageView, Matches};
use serde::Serialize;

use super::trust;

/// Rounds of guided alignment: the second starts from the first's sharper
/// estimate (MODEL.md: 0.78 -> 0.81 at 3 px on the synthetic pairs).
const ALIGN_ROUNDS: usize = 2;

/// The homography estimated from a match set, as printed and written to JSON.
#[derive(Serialize, Debug)]
pub struct HomographyReport {
    /// Maps image-A pixels to image-B pixels; `None` when no estimate was found.
    h: Option<Mat3>,
    /// `inliers[k]`: match `k` is an inlier of `h` (after alignment: it
    /// aligned and is an inlier of the refined estimate).
    inliers: Vec<bool>,
    /// Whether guided patch alignment was asked for.
    align: bool,
    /// Whether the returned `h` is the aligned one.
    aligned: bool,
    /// Whether the estimate passes the trust thresholds
    /// ([`trust::MIN_TRUSTED_INLIERS`], [`trust::MIN_TRUSTED_INLIER_RATIO`]);
    /// false when there is none.
    reliable: bool,
    /// Why there is no estimate, why it is unreliable, or why alignment
    /// kept the first one.
    note: Option<String>,
}

impl HomographyReport {
    /// `inliers[k]`: match `k` is an inlier, when there is an estimate.
    pub fn inliers(&self) -> Option<&[bool]> {
        self.h.as_ref().map(|_| self.inliers.as_slice())
    }

    /// Number of inliers.
    pub fn inlier_count(&self) -> usize {
        self.inliers.iter().filter(|&&i| i).count()
    }

    /// One summary line, and the matrix rows when there is an estimate.
    pub fn summary(&self) -> String {
        let mut text = match &self.h {
            None => "homography: not estimated".to_owned(),
            Some(_) => format!(
                "homography: {} of {} matches are inliers{}",
                self.inlier_count(),
                self.inliers.len(),
                if self.aligned {
                    " (refined by guided patch alignment)"
                } else {
                    ""
                }
            ),
        };
        if let Some(note) = &self.note {
            text.push_str(&format!(" ({note})"));
        }
        if let Some(h) = &self.h {
            for row in h {
                text.push_str(&format!(
                    "\n  [{:>12.6} {:>12.6} {:>12.6}]",
                    row[0], row[1], row[2]
                ));
            }
        }
        text
    }
}

/// Estimates the homography from `a` to `b` of `matches` (LO-RANSAC, MSAC,
/// the evaluation's 3 px), then with `align` refines it by guided patch
/// alignment. A failure is reported in the result, not as an error, so that
/// the matches are still printed and written.
pub fn estimate(
    img_a: &ImageView<'_>,
    img_b: &ImageView<'_>,
    fa: &Features,
    fb: &Features,
    matches: &Matches,
    align: bool,
) -> HomographyReport {
    let (p0, p1) = geometry::matched_points(fa, fb, matches);
    let robust = RobustConfig::homography();
    let mut report = HomographyReport {
        h: None,
        inliers: vec![false; p0.len()],
        align,
        aligned: false,
        reliable: false,
        note: None,
    };
    let first = match geometry::estimate_homography(&p0, &p1, &robust) {
        Ok(first) => first,
        Err(err) => {
            report.note = Some(err.to_string());
            return report;
        }
    };
    let mut best = first;
    if align {
        for round in 0..ALIGN_ROUNDS {
            match geometry::refine_homography_by_alignment(
                img_a,
                img_b,
                &p0,
                &best.h,
                &robust,
                &AlignConfig::default(),
            ) {
                Ok(refined) => {
                    report.aligned = true;
                    best = refined;
                }
                Err(err) => {
                    if round == 0 {
                        report.note = Some(format!("kept the first estimate: {err}"));
                    }
                    break;
                }
            }
        }
    }
    report.h = Some(best.h);
    report.inliers = best.inliers;
    let unreliable = trust::unreliable_note("homography", report.inlier_count(), p0.len());
    report.reliable = unreliable.is_none();
    if let Some(note) = unreliable {
        report.note = Some(match report.note.take() {
            Some(first) => format!("{note}; {first}"),
            None => note,
        });
    }
    report
}
