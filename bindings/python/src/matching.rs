//! `match` and `match_descriptors`: mutual nearest neighbours of two
//! feature sets, or of two descriptor arrays.

use liftfeat::{quant, MatchOptions, Matcher, Matches, Precision, DESCRIPTOR_DIM};
use numpy::{PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::extractor::{flat_to_array, Features};
use crate::to_py;

/// (M, 2) int64 indices `[i, j]` of mutual nearest neighbours: keypoint `i`
/// of `a` with keypoint `j` of `b`. `ratio`: Lowe's test on similarities
/// (None: off); `min_similarity`: cosine floor (None: off); `int8`: compare
/// the int8 descriptors.
#[pyfunction]
#[pyo3(name = "match", signature = (a, b, ratio=None, min_similarity=None, int8=false, threads=1))]
pub fn match_features<'py>(
    py: Python<'py>,
    a: &Features,
    b: &Features,
    ratio: Option<f32>,
    min_similarity: Option<f32>,
    int8: bool,
    threads: usize,
) -> PyResult<Bound<'py, PyArray2<i64>>> {
    let options = options(ratio, min_similarity, int8, threads);
    let (fa, fb) = (&a.inner, &b.inner);
    let matches = py
        .allow_threads(|| Matcher::new(options)?.match_features(fa, fb))
        .map_err(to_py)?;
    to_index_array(py, &matches)
}

/// The matcher settings of the keyword arguments (None: the default).
fn options(
    ratio: Option<f32>,
    min_similarity: Option<f32>,
    int8: bool,
    threads: usize,
) -> MatchOptions {
    let mut options = MatchOptions::new();
    if let Some(r) = ratio {
        options.ratio = r;
    }
    if let Some(s) = min_similarity {
        options.min_cossim = s;
    }
    options.threads = threads;
    options.precision = if int8 {
        Precision::Int8
    } else {
        Precision::F32
    };
    options
}

/// `matches` as an (M, 2) int64 array of `[i, j]`.
fn to_index_array<'py>(py: Python<'py>, matches: &Matches) -> PyResult<Bound<'py, PyArray2<i64>>> {
    let flat: Vec<i64> = matches
        .as_slice()
        .iter()
        .flat_map(|m| [i64::from(m.i), i64::from(m.j)])
        .collect();
    flat_to_array(py, flat, 2)
}

/// [`match_features`] on raw descriptors: `d0` (N0, 64) and `d1` (N1, 64)
/// float32 unit rows, as stored by a map or an HDF5 file. With `int8`,
/// both are quantized as the extractor quantizes its own.
#[pyfunction]
#[pyo3(signature = (d0, d1, ratio=None, min_similarity=None, int8=false, threads=1))]
#[allow(clippy::too_many_arguments)]
pub fn match_descriptors<'py>(
    py: Python<'py>,
    d0: PyReadonlyArray2<'py, f32>,
    d1: PyReadonlyArray2<'py, f32>,
    ratio: Option<f32>,
    min_similarity: Option<f32>,
    int8: bool,
    threads: usize,
) -> PyResult<Bound<'py, PyArray2<i64>>> {
    let rows = |name: &str, d: &PyReadonlyArray2<'py, f32>| -> PyResult<Vec<f32>> {
        let shape = d.shape();
        if shape[1] != DESCRIPTOR_DIM {
            return Err(PyValueError::new_err(format!(
                "{name} must be N x {DESCRIPTOR_DIM}, got shape ({}, {})",
                shape[0], shape[1]
            )));
        }
        Ok(d.as_array().iter().copied().collect())
    };
    let (a, b) = (rows("d0", &d0)?, rows("d1", &d1)?);
    let options = options(ratio, min_similarity, int8, threads);
    let matches = py
        .allow_threads(|| -> liftfeat::Result<Matches> {
            let mut matcher = Matcher::new(options)?;
            let mut out = Matches::new();
            if int8 {
                let quantize = |v: &[f32]| {
                    v.iter()
                        .map(|&x| quant::quantize_one(x))
                        .collect::<Vec<i8>>()
                };
                matcher.match_descriptors_i8(&quantize(&a), &quantize(&b), &mut out)?;
            } else {
                matcher.match_descriptors_f32(&a, &b, &mut out)?;
            }
            Ok(out)
        })
        .map_err(to_py)?;
    to_index_array(py, &matches)
}
