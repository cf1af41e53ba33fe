//! Checks on the point lists given to the estimators.

use super::Point2;
use crate::error::{Error, Result};

/// Below this ratio of the smallest to the largest eigenvalue of the point
/// scatter, the points are taken to lie on one line.
const COLLINEAR_RATIO: f64 = 1e-12;

/// Checks that `p0` and `p1` have the same length, at least `min_points`
/// entries, only finite coordinates, and that neither set lies on one line.
///
/// # Errors
/// [`Error::Geometry`] naming `model` and what was expected.
pub(crate) fn check_pairs(
    p0: &[Point2],
    p1: &[Point2],
    min_points: usize,
    model: &str,
) -> Result<()> {
    if p0.len() != p1.len() {
        return Err(Error::Geometry(format!(
            "{model}: the two point lists must have the same length, found {} and {}",
            p0.len(),
            p1.len()
        )));
    }
    if p0.len() < min_points {
        return Err(Error::Geometry(format!(
            "{model}: needs at least {min_points} point pairs, found {}",
            p0.len()
        )));
    }
    for (which, points) in [("image 0", p0), ("image 1", p1)] {
        if let Some(i) = points
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(Error::Geometry(format!(
                "{model}: point {i} of {which} is not finite ({:?}): all coordinates must be finite",
                points[i]
            )));
        }
        if collinear(points) {
            return Err(Error::Geometry(format!(
                "{model}: the points of {which} all lie on one line (or one point), \
                 which does not determine the model"
            )));
        }
    }
    Ok(())
}

/// Whether all points lie on one line, from the eigenvalues of their scatter matrix.
fn collinear(points: &[Point2]) -> bool {
    let n = points.len().max(1) as f64;
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p[0], y + p[1]));
    let (cx, cy) = (sx / n, sy / n);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in points {
        let (dx, dy) = (p[0] - cx, p[1] - cy);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let half_trace = 0.5 * (sxx + syy);
    let disc = (0.25 * (sxx - syy).powi(2) + sxy * sxy).sqrt();
    let (large, small) = (half_trace + disc, half_trace - disc);
    !(large > 0.0 && small > COLLINEAR_RATIO * large)
}
