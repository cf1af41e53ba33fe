//! Python bindings of liftfeat (the `liftfeat._liftfeat` extension module;
//! `python/liftfeat/__init__.py` is the public face). Arrays are numpy
//! arrays; the work runs with the GIL released; failures raise
//! `liftfeat.LiftfeatError` (a bad argument: `ValueError`) with the
//! library's message.

mod extractor;
mod geometry;
mod matching;

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;

create_exception!(
    _liftfeat,
    LiftfeatError,
    PyException,
    "A liftfeat call failed: an unreadable image or model, no geometry, a run-time error."
);

/// The Python exception for a library error: `ValueError` for a bad
/// argument, [`LiftfeatError`] otherwise.
pub(crate) fn to_py(e: liftfeat::Error) -> PyErr {
    match e {
        liftfeat::Error::Config { .. }
        | liftfeat::Error::InputSize { .. }
        | liftfeat::Error::EmptyImage { .. }
        | liftfeat::Error::ImageBuffer { .. }
        | liftfeat::Error::UnsupportedPixelFormat(_) => PyValueError::new_err(e.to_string()),
        _ => LiftfeatError::new_err(e.to_string()),
    }
}

/// The extension module.
#[pymodule]
fn _liftfeat(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("LiftfeatError", m.py().get_type::<LiftfeatError>())?;
    m.add("DESCRIPTOR_DIM", liftfeat::DESCRIPTOR_DIM)?;
    m.add("USER_BORDER", liftfeat::USER_BORDER)?;
    m.add_class::<extractor::Extractor>()?;
    m.add_class::<extractor::Features>()?;
    m.add_function(wrap_pyfunction!(matching::match_features, m)?)?;
    m.add_function(wrap_pyfunction!(matching::match_descriptors, m)?)?;
    m.add_function(wrap_pyfunction!(geometry::estimate_homography, m)?)?;
    m.add_function(wrap_pyfunction!(geometry::estimate_pose, m)?)?;
    Ok(())
}
