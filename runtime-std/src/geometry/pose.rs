//! Relative pose from an essential matrix: the four `(R, t)` decompositions
//! and the cheirality test that picks the one with points in front of both cameras.

use nalgebra::{Matrix3, Vector3};

use super::linalg::homogeneous;
use super::Point2;

/// Below this squared norm of `q1 x R q0` the two rays are parallel (a point
/// at infinity) and give no depth.
const MIN_PARALLAX_SQ: f64 = 1e-18;

/// A rotation and unit translation with `x_cam1 = R x_cam0 + t`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Pose {
    /// Rotation from camera 0 to camera 1.
    pub r: Matrix3<f64>,
    /// Unit translation.
    pub t: Vector3<f64>,
}

/// The four poses `E = [t]x R` allows, with `det(R) = +1`.
pub(crate) fn decompose(e: &Matrix3<f64>) -> Option<[Pose; 4]> {
    let svd = e.try_svd(true, true, f64::EPSILON, 0)?;
    let (mut u, mut v_t) = (svd.u?, svd.v_t?);
    if u.determinant() < 0.0 {
        u = -u;
    }
    if v_t.determinant() < 0.0 {
        v_t = -v_t;
    }
    // The third left singular vector belongs to the zero singular value.
    let zero = svd.singular_values.imin();
    let order = [(zero + 1) % 3, (zero + 2) % 3, zero];
    let u = Matrix3::from_columns(&[u.column(order[0]), u.column(order[1]), u.column(order[2])]);
    let v_t = Matrix3::from_rows(&[v_t.row(order[0]), v_t.row(order[1]), v_t.row(order[2])]);
    let w = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let (ra, rb) = (u * w * v_t, u * w.transpose() * v_t);
    let t: Vector3<f64> = u.column(2).into_owned();
    Some([
        Pose { r: ra, t },
        Pose { r: ra, t: -t },
        Pose { r: rb, t },
        Pose { r: rb, t: -t },
    ])
}

/// Whether the point seen at `q0` and `q1` (normalized) triangulates in
/// front of both cameras under `pose`.
pub(crate) fn in_front(pose: &Pose, q0: &Point2, q1: &Point2) -> bool {
    let (a, b) = (homogeneous(q0), homogeneous(q1));
    let ra = pose.r * a;
    let cross_r = b.cross(&ra);
    let cross_t = b.cross(&pose.t);
    let denom = cross_r.norm_squared();
    if denom.is_nan() || denom <= MIN_PARALLAX_SQ {
        return false;
    }
    // depth0 * (b x R a) + b x t = 0, least squares in depth0.
    let depth0 = -cross_t.dot(&cross_r) / denom;
    let depth1 = (ra * depth0 + pose.t)[2];
    depth0 > 0.0 && depth1 > 0.0 && depth0.is_finite() && depth1.is_finite()
}

/// The pose of `e` with the most of the `candidates` pairs in front of both
/// cameras, with its mask over all pairs (false outside `candidates`).
pub(crate) fn recover(
    e: &Matrix3<f64>,
    q0: &[Point2],
    q1: &[Point2],
    candidates: &[bool],
) -> Option<(Pose, Vec<bool>)> {
    let poses = decompose(e)?;
    let mut best: Option<(Pose, Vec<bool>, usize)> = None;
    for pose in poses {
        let mask: Vec<bool> = candidates
            .iter()
            .zip(q0.iter().zip(q1))
            .map(|(&c, (a, b))| c && in_front(&pose, a, b))
            .collect();
        let count = mask.iter().filter(|&&m| m).count();
        if best.as_ref().is_none_or(|b| count > b.2) {
            best = Some((pose, mask, count));
        }
    }
    best.map(|(pose, mask, _)| (pose, mask))
}
