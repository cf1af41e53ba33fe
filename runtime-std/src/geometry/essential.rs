//! [`estimate_pose`]: the 5-point essential matrix inside LO-RANSAC,
//! then the relative pose by the cheirality test.

use nalgebra::Matrix3;

use super::config::{RobustConfig, Scoring};
use super::five_point::{self, SAMPLE_SIZE};
use super::fundamental::{enforce_rank2, epipolar_row, sampson_sq};
use super::intrinsics::Intrinsics;
use super::linalg::{
    from_na, is_finite, least_squares_matrix, unit_frobenius, Row9, MAX_SOLVER_ITERATIONS,
};
use super::magsac::MagsacLoss;
use super::points::check_pairs;
use super::pose;
use super::ransac::{self, Consensus, Estimator, Loss};
use super::{Mat3, Point2};
use crate::error::{Error, Result};

/// Pairs a least-squares (8-point) refit needs.
const MIN_REFIT: usize = 8;

/// An essential matrix, the relative pose it gives, and the inliers.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseEstimate {
    /// `q1^T e q0 = 0` for normalized coordinates `q = K^-1 [x, y, 1]`;
    /// unit Frobenius norm, `e = [t]x r` up to scale.
    pub e: Mat3,
    /// Rotation from camera 0 to camera 1: `x_cam1 = r x_cam0 + t`.
    pub r: Mat3,
    /// Translation direction, `|t| = 1` (the scale is not observable).
    pub t: [f64; 3],
    /// `inliers[k]`: pair `k` is within the epipolar threshold and
    /// triangulates in front of both cameras (as OpenCV's `recoverPose` mask).
    pub inliers: Vec<bool>,
}

/// Estimates the relative pose of camera 1 to camera 0 from pixel matches
/// `p0`, `p1` and the intrinsics `k0`, `k1`. Inliers have a Sampson
/// distance of at most `cfg.threshold_px` pixels, converted to normalized
/// units by the mean focal length of both cameras.
///
/// # Errors
/// [`Error::Config`] for a bad `cfg`; [`Error::Geometry`] for bad
/// intrinsics, lists of different length, fewer than 5 pairs, non-finite or
/// collinear points, or when no sample gives an essential matrix with
/// points in front of both cameras.
pub fn estimate_pose(
    p0: &[Point2],
    p1: &[Point2],
    k0: &Intrinsics,
    k1: &Intrinsics,
    cfg: &RobustConfig,
) -> Result<PoseEstimate> {
    cfg.validate()?;
    k0.validate("camera 0")?;
    k1.validate("camera 1")?;
    check_pairs(p0, p1, SAMPLE_SIZE, "essential matrix")?;
    let q0: Vec<Point2> = p0.iter().map(|p| k0.normalize(p)).collect();
    let q1: Vec<Point2> = p1.iter().map(|p| k1.normalize(p)).collect();
    if q0.iter().chain(&q1).flatten().any(|v| !v.is_finite()) {
        return Err(Error::Geometry(
            "essential matrix: normalized coordinates overflow: points or intrinsics out of range"
                .into(),
        ));
    }
    let threshold = cfg.threshold_px / (0.5 * (k0.mean_focal() + k1.mean_focal()));
    let threshold_sq = threshold * threshold;
    let est = EssentialFit { q0: &q0, q1: &q1 };
    let loss = match cfg.scoring {
        Scoring::Msac => Loss::Msac,
        Scoring::MagsacPlusPlus => Loss::Magsac(MagsacLoss::new(threshold)),
    };
    let consensus = Consensus { threshold_sq, loss };
    let best = ransac::run_with(&est, cfg, &consensus).ok_or_else(|| {
        Error::Geometry(format!(
            "essential matrix: no sample of 5 pairs out of {} gave an essential matrix \
             (the points may be degenerate)",
            p0.len()
        ))
    })?;
    let epipolar = ransac::inlier_mask(&est, &best.model, threshold_sq);
    let (pose, inliers) = pose::recover(&best.model, &q0, &q1, &epipolar)
        .filter(|(_, mask)| mask.iter().any(|&m| m))
        .ok_or_else(|| {
            Error::Geometry(
                "essential matrix: no decomposition puts the inliers in front of both cameras"
                    .into(),
            )
        })?;
    Ok(PoseEstimate {
        e: from_na(&best.model),
        r: from_na(&pose.r),
        t: [pose.t[0], pose.t[1], pose.t[2]],
        inliers,
    })
}

/// The closest essential matrix (singular values `1, 1, 0`), unit norm.
fn project_essential(m: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let rank2 = enforce_rank2(m)?;
    let svd = rank2.try_svd(true, true, f64::EPSILON, MAX_SOLVER_ITERATIONS)?;
    let (u, v_t) = (svd.u?, svd.v_t?);
    let mut s = svd.singular_values;
    let zero = s.imin();
    for (k, v) in s.iter_mut().enumerate() {
        *v = if k == zero { 0.0 } else { 1.0 };
    }
    unit_frobenius(&(u * Matrix3::from_diagonal(&s) * v_t))
}

/// The essential matrix closest to the least-squares solution of `rows`.
fn fit_rows(rows: &[Row9]) -> Option<Matrix3<f64>> {
    let e = project_essential(&least_squares_matrix(rows)?)?;
    is_finite(&e).then_some(e)
}

/// Normalized pairs for the driver.
struct EssentialFit<'a> {
    q0: &'a [Point2],
    q1: &'a [Point2],
}

impl Estimator for EssentialFit<'_> {
    type Model = Matrix3<f64>;
    const SAMPLE_SIZE: usize = SAMPLE_SIZE;
    const MIN_REFIT: usize = MIN_REFIT;

    fn len(&self) -> usize {
        self.q0.len()
    }

    fn fit_minimal(&self, sample: &[usize], out: &mut Vec<Self::Model>) {
        let a: [Point2; SAMPLE_SIZE] = core::array::from_fn(|k| self.q0[sample[k]]);
        let b: [Point2; SAMPLE_SIZE] = core::array::from_fn(|k| self.q1[sample[k]]);
        five_point::solve(&a, &b, out);
    }

    fn fit_inliers(&self, inliers: &[usize]) -> Option<Self::Model> {
        let rows: Vec<Row9> = inliers
            .iter()
            .map(|&i| epipolar_row(&self.q0[i], &self.q1[i]))
            .collect();
        fit_rows(&rows)
    }

    /// Each epipolar row scaled by the square root of its weight.
    fn fit_weighted(&self, idx: &[usize], weights: &[f64]) -> Option<Self::Model> {
        let rows: Vec<Row9> = idx
            .iter()
            .zip(weights)
            .map(|(&i, &w)| epipolar_row(&self.q0[i], &self.q1[i]).map(|v| v * w.sqrt()))
            .collect();
        fit_rows(&rows)
    }

    fn residual_sq(&self, e: &Self::Model, i: usize) -> f64 {
        sampson_sq(e, &self.q0[i], &self.q1[i])
    }
}
