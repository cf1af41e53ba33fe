//! Shape checks of descriptor sets.

use super::kernel::NO_MATCH;
use super::kernel_i8::MAX_I8_DIM;
use crate::error::{Error, ShapeError};

/// Refuses int8 dimensions whose `i32` dot products could overflow.
pub(crate) fn check_i8_dim(dim: usize) -> Result<(), Error> {
    if dim > MAX_I8_DIM {
        return Err(ShapeError {
            what: "int8 descriptor dimension (maximum)",
            expected: MAX_I8_DIM,
            actual: dim,
        }
        .into());
    }
    Ok(())
}

/// Numbers of descriptors in `a` and `b` (lengths in elements), checked.
pub(crate) fn counts(a_len: usize, b_len: usize, dim: usize) -> Result<(usize, usize), Error> {
    if dim == 0 {
        return Err(ShapeError {
            what: "descriptor dimension",
            expected: 1,
            actual: 0,
        }
        .into());
    }
    Ok((
        count("descriptors a (multiple of dim)", a_len, dim)?,
        count("descriptors b (multiple of dim)", b_len, dim)?,
    ))
}

/// Number of descriptors in `data`, checked.
fn count(what: &'static str, len: usize, dim: usize) -> Result<usize, Error> {
    let n = len / dim;
    if n * dim != len {
        return Err(ShapeError {
            what,
            expected: n.saturating_add(1) * dim,
            actual: len,
        }
        .into());
    }
    if u32::try_from(n).map_or(true, |v| v == NO_MATCH) {
        return Err(ShapeError {
            what,
            expected: NO_MATCH as usize,
            actual: n,
        }
        .into());
    }
    Ok(n)
}
