//! `match_features`: mutual nearest neighbours of two feature sets.

use liftfeat::{MatchOptions, Matcher, Precision};
use numpy::PyArray2;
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
    let (fa, fb) = (&a.inner, &b.inner);
    let matches = py
        .allow_threads(|| Matcher::new(options)?.match_features(fa, fb))
        .map_err(to_py)?;
    let flat: Vec<i64> = matches
        .as_slice()
        .iter()
        .flat_map(|m| [i64::from(m.i), i64::from(m.j)])
        .collect();
    flat_to_array(py, flat, 2)
}
