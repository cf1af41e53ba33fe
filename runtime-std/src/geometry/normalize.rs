//! Hartley normalization: move the points' centroid to the origin and scale
//! their mean distance to it to sqrt(2), which conditions the linear solvers.

use nalgebra::Matrix3;

use super::Point2;

/// Target mean distance of normalized points from the origin.
const TARGET_MEAN_DISTANCE: f64 = core::f64::consts::SQRT_2;

/// Points after a similarity transform, with that transform.
pub(crate) struct Normalized {
    /// The transformed points.
    pub points: Vec<Point2>,
    /// The transform `T`: `normalized = T [x, y, 1]`.
    pub transform: Matrix3<f64>,
}

/// Normalizes `points`. Points all at one place get the identity scale.
pub(crate) fn normalize(points: &[Point2]) -> Normalized {
    let n = points.len().max(1) as f64;
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p[0], y + p[1]));
    let (cx, cy) = (sx / n, sy / n);
    let mean_dist = points
        .iter()
        .map(|p| ((p[0] - cx).powi(2) + (p[1] - cy).powi(2)).sqrt())
        .sum::<f64>()
        / n;
    let scale = if mean_dist > 0.0 && mean_dist.is_finite() {
        TARGET_MEAN_DISTANCE / mean_dist
    } else {
        1.0
    };
    let transform = Matrix3::new(
        scale,
        0.0,
        -scale * cx,
        0.0,
        scale,
        -scale * cy,
        0.0,
        0.0,
        1.0,
    );
    let points = points
        .iter()
        .map(|p| [scale * (p[0] - cx), scale * (p[1] - cy)])
        .collect();
    Normalized { points, transform }
}
