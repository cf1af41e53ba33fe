//! HPatches homography metrics: the corner error of an estimated
//! homography and the mean homography accuracy (MHA), split by sequence kind.

use super::hpatches::SequenceKind;
use super::{Mat3, Point2};

/// The thresholds of the paper's table, in pixels.
pub const MHA_THRESHOLDS_PX: [f64; 3] = [3.0, 5.0, 7.0];

/// Maps `p` by `h` (`h` times `[x, y, 1]`, divided by the third
/// coordinate); `None` when that coordinate is zero or the result is not finite.
pub fn apply_homography(h: &Mat3, p: Point2) -> Option<Point2> {
    let v = h.map(|row| row[0] * p[0] + row[1] * p[1] + row[2]);
    let out = [v[0] / v[2], v[1] / v[2]];
    (v[2] != 0.0 && out.iter().all(|c| c.is_finite())).then_some(out)
}

/// Mean distance between the 4 corners `(0,0), (w,0), (w,h), (0,h)` of
/// image 1 mapped by `h_est` and by `h_gt`, in pixels. Infinity when a
/// corner cannot be mapped (a degenerate or non-finite estimate, or a bad
/// size): a failed estimate counts as a miss at every threshold.
pub fn corner_error(h_est: &Mat3, h_gt: &Mat3, width: f64, height: f64) -> f64 {
    let corners = [[0.0, 0.0], [width, 0.0], [width, height], [0.0, height]];
    let mut sum = 0.0;
    for c in corners {
        let (Some(a), Some(b)) = (apply_homography(h_est, c), apply_homography(h_gt, c)) else {
            return f64::INFINITY;
        };
        sum += (a[0] - b[0]).hypot(a[1] - b[1]);
    }
    let mean = sum / corners.len() as f64;
    if mean.is_finite() {
        mean
    } else {
        f64::INFINITY
    }
}

/// Fraction of `errors` at or below `threshold`; NaN errors count as misses.
/// `None` for an empty list.
pub fn accuracy(errors: &[f64], threshold: f64) -> Option<f64> {
    if errors.is_empty() {
        return None;
    }
    let hits = errors.iter().filter(|&&e| e <= threshold).count();
    Some(hits as f64 / errors.len() as f64)
}

/// Corner errors of every evaluated pair, by sequence kind.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HomographyAccuracy {
    illumination: Vec<f64>,
    viewpoint: Vec<f64>,
}

impl HomographyAccuracy {
    /// No pair yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one pair's corner error (infinity for a failed estimate).
    pub fn push(&mut self, kind: SequenceKind, error: f64) {
        match kind {
            SequenceKind::Illumination => self.illumination.push(error),
            SequenceKind::Viewpoint => self.viewpoint.push(error),
        }
    }

    /// The corner errors of one kind, in the order pushed.
    pub fn errors(&self, kind: SequenceKind) -> &[f64] {
        match kind {
            SequenceKind::Illumination => &self.illumination,
            SequenceKind::Viewpoint => &self.viewpoint,
        }
    }

    /// Number of pairs of `kind`, or of both kinds for `None`.
    pub fn count(&self, kind: Option<SequenceKind>) -> usize {
        match kind {
            Some(k) => self.errors(k).len(),
            None => self.illumination.len() + self.viewpoint.len(),
        }
    }

    /// MHA at `threshold` pixels over `kind`, or over both kinds for `None`;
    /// `None` when there is no such pair.
    pub fn mha(&self, kind: Option<SequenceKind>, threshold: f64) -> Option<f64> {
        match kind {
            Some(k) => accuracy(self.errors(k), threshold),
            None => {
                let all: Vec<f64> = self
                    .illumination
                    .iter()
                    .chain(&self.viewpoint)
                    .copied()
                    .collect();
                accuracy(&all, threshold)
            }
        }
    }
}
