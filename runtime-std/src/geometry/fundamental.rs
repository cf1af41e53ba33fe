//! [`estimate_fundamental`]: normalized 8-point with rank-2 enforcement
//! inside LO-RANSAC, scored by the Sampson distance.

use nalgebra::Matrix3;

use super::config::RobustConfig;
use super::linalg::{
    from_na, is_finite, least_squares_matrix, unit_frobenius, Row9, MAX_SOLVER_ITERATIONS,
};
use super::normalize::normalize;
use super::points::check_pairs;
use super::ransac::{self, Estimator};
use super::{Mat3, Point2};
use crate::error::{Error, Result};

/// Points in a minimal sample of the 8-point algorithm.
const SAMPLE_SIZE: usize = 8;

/// A fundamental matrix with its inliers.
#[derive(Clone, Debug, PartialEq)]
pub struct FundamentalEstimate {
    /// `[x1, y1, 1] f [x0, y0, 1]^T = 0` for pixels of image 0 and image 1;
    /// rank 2, unit Frobenius norm.
    pub f: Mat3,
    /// `inliers[k]`: the Sampson distance of pair `k` is within the threshold.
    pub inliers: Vec<bool>,
}

/// Estimates the fundamental matrix of the matches `p0` (image 0) and `p1`
/// (image 1), in pixels. Inliers have a Sampson distance of at most
/// `cfg.threshold_px`.
///
/// # Errors
/// [`Error::Config`] for a bad `cfg` (MAGSAC++ scoring included); [`Error::Geometry`] if the lists
/// differ in length, have fewer than 8 pairs, hold a non-finite value, are
/// collinear, or no sample gives a fundamental matrix.
pub fn estimate_fundamental(
    p0: &[Point2],
    p1: &[Point2],
    cfg: &RobustConfig,
) -> Result<FundamentalEstimate> {
    cfg.validate_msac("Scoring::Msac for a fundamental matrix (MAGSAC++ is implemented for the essential matrix only)")?;
    check_pairs(p0, p1, SAMPLE_SIZE, "fundamental matrix")?;
    let est = FundamentalFit::new(p0, p1);
    let threshold_sq = cfg.threshold_px * cfg.threshold_px;
    let best = ransac::run(&est, cfg, threshold_sq).ok_or_else(|| {
        Error::Geometry(format!(
            "fundamental matrix: no sample of 8 pairs out of {} gave a rank-2 matrix \
             (the points may be degenerate)",
            p0.len()
        ))
    })?;
    let inliers = ransac::inlier_mask(&est, &best.model, threshold_sq);
    Ok(FundamentalEstimate {
        f: from_na(&best.model),
        inliers,
    })
}

/// The epipolar row of `x0 -> x1` for `x1^T F x0 = 0`, F row-major.
pub(crate) fn epipolar_row(x0: &Point2, x1: &Point2) -> Row9 {
    let (a, b, c, d) = (x0[0], x0[1], x1[0], x1[1]);
    [c * a, c * b, c, d * a, d * b, d, a, b, 1.0]
}

/// Squared Sampson distance of `x0 -> x1` under `f`; infinite when undefined.
pub(crate) fn sampson_sq(f: &Matrix3<f64>, x0: &Point2, x1: &Point2) -> f64 {
    let ([a, b], [c, d]) = (*x0, *x1);
    // F x0 and F^T x1, written out: this runs for every pair and sample.
    let fa0 = f[(0, 0)] * a + f[(0, 1)] * b + f[(0, 2)];
    let fa1 = f[(1, 0)] * a + f[(1, 1)] * b + f[(1, 2)];
    let fa2 = f[(2, 0)] * a + f[(2, 1)] * b + f[(2, 2)];
    let fb0 = f[(0, 0)] * c + f[(1, 0)] * d + f[(2, 0)];
    let fb1 = f[(0, 1)] * c + f[(1, 1)] * d + f[(2, 1)];
    let num = c * fa0 + d * fa1 + fa2;
    let den = fa0 * fa0 + fa1 * fa1 + fb0 * fb0 + fb1 * fb1;
    let r = num * num / den;
    if r.is_finite() {
        r
    } else {
        f64::INFINITY
    }
}

/// The closest rank-2 matrix (zeroes the smallest singular value).
pub(crate) fn enforce_rank2(m: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let svd = m.try_svd(true, true, f64::EPSILON, MAX_SOLVER_ITERATIONS)?;
    let (u, v_t) = (svd.u?, svd.v_t?);
    let mut s = svd.singular_values;
    let smallest = s.imin();
    s[smallest] = 0.0;
    Some(u * Matrix3::from_diagonal(&s) * v_t)
}

/// The pairs in pixels and Hartley-normalized, for the driver.
struct FundamentalFit<'a> {
    p0: &'a [Point2],
    p1: &'a [Point2],
    n0: Vec<Point2>,
    n1: Vec<Point2>,
    t0: Matrix3<f64>,
    t1: Matrix3<f64>,
}

impl<'a> FundamentalFit<'a> {
    fn new(p0: &'a [Point2], p1: &'a [Point2]) -> Self {
        let (a, b) = (normalize(p0), normalize(p1));
        Self {
            p0,
            p1,
            n0: a.points,
            n1: b.points,
            t0: a.transform,
            t1: b.transform,
        }
    }

    /// Normalized 8-point through the pairs `idx`, rank 2, back in pixels.
    fn eight_point(&self, idx: &[usize]) -> Option<Matrix3<f64>> {
        let rows: Vec<Row9> = idx
            .iter()
            .map(|&i| epipolar_row(&self.n0[i], &self.n1[i]))
            .collect();
        let fn_ = enforce_rank2(&least_squares_matrix(&rows)?)?;
        let f = unit_frobenius(&(self.t1.transpose() * fn_ * self.t0))?;
        is_finite(&f).then_some(f)
    }
}

impl Estimator for FundamentalFit<'_> {
    type Model = Matrix3<f64>;
    const SAMPLE_SIZE: usize = SAMPLE_SIZE;
    const MIN_REFIT: usize = SAMPLE_SIZE;

    fn len(&self) -> usize {
        self.p0.len()
    }

    fn fit_minimal(&self, sample: &[usize], out: &mut Vec<Self::Model>) {
        out.extend(self.eight_point(sample));
    }

    fn fit_inliers(&self, inliers: &[usize]) -> Option<Self::Model> {
        self.eight_point(inliers)
    }

    fn residual_sq(&self, f: &Self::Model, i: usize) -> f64 {
        sampson_sq(f, &self.p0[i], &self.p1[i])
    }
}
