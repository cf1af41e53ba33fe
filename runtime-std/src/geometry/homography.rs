//! [`estimate_homography`]: normalized 4-point DLT inside LO-RANSAC.

use nalgebra::Matrix3;

use super::config::RobustConfig;
use super::linalg::{from_na, is_finite, least_squares_matrix, unit_frobenius, Row9};
use super::normalize::normalize;
use super::points::check_pairs;
use super::ransac::{self, Estimator, Scored};
use super::refine_homography::refine;
use super::{Mat3, Point2};
use crate::error::{Error, Result};

/// Points in a minimal homography sample.
const SAMPLE_SIZE: usize = 4;
/// Below this `|w|` a point maps to infinity.
const MIN_W: f64 = 1e-12;
/// Below this determinant (unit-norm homography in normalized coordinates)
/// the homography is singular: it maps the plane onto a line.
const MIN_NORMALIZED_DET: f64 = 1e-10;
/// Twice a triangle's area below this (in normalized units) counts as collinear.
const MIN_TRIANGLE: f64 = 1e-9;

/// A homography with its inliers.
#[derive(Clone, Debug, PartialEq)]
pub struct HomographyEstimate {
    /// Maps pixels of image 0 to image 1: `[x1, y1, 1] ~ h [x0, y0, 1]`,
    /// scaled so that `h[2][2] = 1` (unit Frobenius norm if that entry is 0).
    pub h: Mat3,
    /// `inliers[k]`: pair `k` maps within the threshold.
    pub inliers: Vec<bool>,
}

/// Estimates the homography mapping `p0` (image 0) onto `p1` (image 1).
/// Inliers have a transfer error `|p1 - H p0|` of at most
/// `cfg.threshold_px` pixels. The model is refit to all inliers at the end.
///
/// # Errors
/// [`Error::Config`] for a bad `cfg` (MAGSAC++ scoring included); [`Error::Geometry`] if the lists
/// differ in length, have fewer than 4 pairs, hold a non-finite value, are
/// collinear, or no sample gives a homography.
pub fn estimate_homography(
    p0: &[Point2],
    p1: &[Point2],
    cfg: &RobustConfig,
) -> Result<HomographyEstimate> {
    cfg.validate_msac(
        "Scoring::Msac for a homography (MAGSAC++ is implemented for the essential matrix only)",
    )?;
    check_pairs(p0, p1, SAMPLE_SIZE, "homography")?;
    let est = HomographyFit::new(p0, p1);
    let threshold_sq = cfg.threshold_px * cfg.threshold_px;
    let best = ransac::run(&est, cfg, threshold_sq).ok_or_else(|| {
        Error::Geometry(format!(
            "homography: no sample of 4 pairs out of {} gave a homography \
             (the points may be degenerate: repeated or three on a line)",
            p0.len()
        ))
    })?;
    let h = est.refined(best, threshold_sq);
    let inliers = ransac::inlier_mask(&est, &h, threshold_sq);
    Ok(HomographyEstimate {
        h: from_na(&scaled(&h)),
        inliers,
    })
}

/// `h / h[2][2]`, or `h` if that entry is (near) zero.
fn scaled(h: &Matrix3<f64>) -> Matrix3<f64> {
    let w = h[(2, 2)];
    if w.abs() > MIN_W {
        h / w
    } else {
        *h
    }
}

/// The two DLT rows of `x -> u`: `u x (H x) = 0`.
fn dlt_rows(x: &Point2, u: &Point2) -> [Row9; 2] {
    let (x0, y0, x1, y1) = (x[0], x[1], u[0], u[1]);
    [
        [-x0, -y0, -1.0, 0.0, 0.0, 0.0, x1 * x0, x1 * y0, x1],
        [0.0, 0.0, 0.0, -x0, -y0, -1.0, y1 * x0, y1 * y0, y1],
    ]
}

/// Twice the signed area of triangle `a b c`.
fn orientation(a: &Point2, b: &Point2, c: &Point2) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// The pairs in pixels and Hartley-normalized, for the driver.
struct HomographyFit<'a> {
    p0: &'a [Point2],
    p1: &'a [Point2],
    n0: Vec<Point2>,
    n1: Vec<Point2>,
    t0: Matrix3<f64>,
    t0_inv: Matrix3<f64>,
    t1: Matrix3<f64>,
    t1_inv: Matrix3<f64>,
}

impl<'a> HomographyFit<'a> {
    fn new(p0: &'a [Point2], p1: &'a [Point2]) -> Self {
        let (a, b) = (normalize(p0), normalize(p1));
        let t0_inv = a.transform.try_inverse().unwrap_or_else(Matrix3::identity);
        let t1_inv = b.transform.try_inverse().unwrap_or_else(Matrix3::identity);
        Self {
            p0,
            p1,
            n0: a.points,
            n1: b.points,
            t0: a.transform,
            t0_inv,
            t1: b.transform,
            t1_inv,
        }
    }

    /// `best` refined by Levenberg-Marquardt on its inliers (in normalized
    /// coordinates, where the transfer error is the pixel error times the
    /// scale of image 1), kept only if its MSAC cost is no worse.
    fn refined(&self, best: Scored<Matrix3<f64>>, threshold_sq: f64) -> Matrix3<f64> {
        let inliers = ransac::inlier_indices(self, &best.model, threshold_sq);
        let hn = self.t1 * best.model * self.t0_inv;
        let refined = refine(&hn, &self.n0, &self.n1, &inliers);
        unit_frobenius(&(self.t1_inv * refined * self.t0))
            .filter(|h| ransac::cost(self, h, threshold_sq) <= best.cost)
            .unwrap_or(best.model)
    }

    /// DLT through the pairs `idx` in normalized coordinates, back in pixels.
    fn dlt(&self, idx: &[usize]) -> Option<Matrix3<f64>> {
        let rows: Vec<Row9> = idx
            .iter()
            .flat_map(|&i| dlt_rows(&self.n0[i], &self.n1[i]))
            .collect();
        let hn = least_squares_matrix(&rows)?;
        if hn.determinant().abs() < MIN_NORMALIZED_DET {
            return None;
        }
        let h = unit_frobenius(&(self.t1_inv * hn * self.t0))?;
        is_finite(&h).then_some(h)
    }

    /// A sample is usable if no three of its points are collinear in either
    /// image and the four triangles keep (or all flip) their orientation.
    fn good_sample(&self, s: &[usize]) -> bool {
        const TRIPLES: [[usize; 3]; 4] = [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]];
        let mut signs = [0.0; 4];
        for (k, t) in TRIPLES.iter().enumerate() {
            let a = orientation(&self.n0[s[t[0]]], &self.n0[s[t[1]]], &self.n0[s[t[2]]]);
            let b = orientation(&self.n1[s[t[0]]], &self.n1[s[t[1]]], &self.n1[s[t[2]]]);
            if a.abs() < MIN_TRIANGLE || b.abs() < MIN_TRIANGLE {
                return false;
            }
            signs[k] = (a * b).signum();
        }
        signs.iter().all(|&s| s == signs[0])
    }
}

impl Estimator for HomographyFit<'_> {
    type Model = Matrix3<f64>;
    const SAMPLE_SIZE: usize = SAMPLE_SIZE;
    const MIN_REFIT: usize = SAMPLE_SIZE;

    fn len(&self) -> usize {
        self.p0.len()
    }

    fn fit_minimal(&self, sample: &[usize], out: &mut Vec<Self::Model>) {
        if self.good_sample(sample) {
            out.extend(self.dlt(sample));
        }
    }

    fn fit_inliers(&self, inliers: &[usize]) -> Option<Self::Model> {
        self.dlt(inliers)
    }

    fn residual_sq(&self, h: &Self::Model, i: usize) -> f64 {
        let (x, u) = (self.p0[i], self.p1[i]);
        let w = h[(2, 0)] * x[0] + h[(2, 1)] * x[1] + h[(2, 2)];
        if w.abs() < MIN_W {
            return f64::INFINITY;
        }
        let px = (h[(0, 0)] * x[0] + h[(0, 1)] * x[1] + h[(0, 2)]) / w;
        let py = (h[(1, 0)] * x[0] + h[(1, 1)] * x[1] + h[(1, 2)]) / w;
        let r = (px - u[0]).powi(2) + (py - u[1]).powi(2);
        if r.is_nan() {
            f64::INFINITY
        } else {
            r
        }
    }
}
