//! Robust homography and relative pose from matched points.

use liftfeat::{
    estimate_homography as homography, estimate_pose as pose, Intrinsics, Point2, RobustConfig,
};
use numpy::{PyArray1, PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::extractor::flat_to_array;
use crate::to_py;

/// An (N, 2) float array as points.
fn points(name: &str, a: &PyReadonlyArray2<'_, f64>) -> PyResult<Vec<Point2>> {
    if a.shape()[1] != 2 {
        return Err(PyValueError::new_err(format!(
            "{name} must be N x 2, got shape {:?}",
            a.shape()
        )));
    }
    Ok(a.as_array()
        .rows()
        .into_iter()
        .map(|r| [r[0], r[1]])
        .collect())
}

/// A 3 x 3 camera matrix as intrinsics.
fn camera(name: &str, k: &PyReadonlyArray2<'_, f64>) -> PyResult<Intrinsics> {
    if k.shape() != [3, 3] {
        return Err(PyValueError::new_err(format!(
            "{name} must be 3 x 3, got shape {:?}",
            k.shape()
        )));
    }
    let k = k.as_array();
    Ok(Intrinsics::new(k[[0, 0]], k[[1, 1]], k[[0, 2]], k[[1, 2]]))
}

/// A matrix (3 x 3) or vector result.
type Matrix<'py> = Bound<'py, PyArray2<f64>>;
/// An inlier mask.
type Mask<'py> = Bound<'py, PyArray1<bool>>;

/// A 3 x 3 matrix as a numpy array.
fn mat3<'py>(py: Python<'py>, m: &[[f64; 3]; 3]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    flat_to_array(py, m.iter().flatten().copied().collect(), 3)
}

/// `(H, inliers)`: the homography (3 x 3, `x1 ~ H x0`) of the matched points
/// `pts0`, `pts1` (N x 2 float64, pixels) by LO-RANSAC with MSAC scoring,
/// and the (N,) bool inlier mask.
#[pyfunction]
#[pyo3(signature = (pts0, pts1, threshold=3.0, seed=0))]
pub fn estimate_homography<'py>(
    py: Python<'py>,
    pts0: PyReadonlyArray2<'py, f64>,
    pts1: PyReadonlyArray2<'py, f64>,
    threshold: f64,
    seed: u64,
) -> PyResult<(Matrix<'py>, Mask<'py>)> {
    let (p0, p1) = (points("pts0", &pts0)?, points("pts1", &pts1)?);
    let mut cfg = RobustConfig::homography().with_threshold_px(threshold);
    cfg.seed = seed;
    let est = py
        .allow_threads(|| homography(&p0, &p1, &cfg))
        .map_err(to_py)?;
    Ok((mat3(py, &est.h)?, PyArray1::from_vec(py, est.inliers)))
}

/// `(R, t, inliers)`: the relative pose (`x_cam1 = R x_cam0 + t`, `t` of
/// unit length) from the essential matrix of the matched points, with the
/// 3 x 3 camera matrices `k0`, `k1`; the threshold is in pixels.
#[pyfunction]
#[pyo3(signature = (pts0, pts1, k0, k1, threshold=1.0, seed=0))]
pub fn estimate_pose<'py>(
    py: Python<'py>,
    pts0: PyReadonlyArray2<'py, f64>,
    pts1: PyReadonlyArray2<'py, f64>,
    k0: PyReadonlyArray2<'py, f64>,
    k1: PyReadonlyArray2<'py, f64>,
    threshold: f64,
    seed: u64,
) -> PyResult<(Matrix<'py>, Bound<'py, PyArray1<f64>>, Mask<'py>)> {
    let (p0, p1) = (points("pts0", &pts0)?, points("pts1", &pts1)?);
    let (c0, c1) = (camera("k0", &k0)?, camera("k1", &k1)?);
    let mut cfg = RobustConfig::essential().with_threshold_px(threshold);
    cfg.seed = seed;
    let est = py
        .allow_threads(|| pose(&p0, &p1, &c0, &c1, &cfg))
        .map_err(to_py)?;
    Ok((
        mat3(py, &est.r)?,
        PyArray1::from_vec(py, est.t.to_vec()),
        PyArray1::from_vec(py, est.inliers),
    ))
}
