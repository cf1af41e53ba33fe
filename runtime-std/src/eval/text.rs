//! Reading the small text files of the evaluation layouts: whole files with
//! a size limit, numbers with the file and line in every error.

use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};

/// Largest text file read (a pairs list of 1500 lines is about 0.5 MB).
pub(crate) const MAX_TEXT_BYTES: u64 = 64 * 1024 * 1024;

/// An [`Error::EvalData`] for `path`.
pub(crate) fn data_error(path: &Path, reason: impl Into<String>) -> Error {
    Error::EvalData {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// Reads a UTF-8 text file of at most [`MAX_TEXT_BYTES`].
pub(crate) fn read_text(path: &Path) -> Result<String> {
    let file = std::fs::File::open(path).map_err(|e| data_error(path, e.to_string()))?;
    let mut text = String::new();
    file.take(MAX_TEXT_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(|e| data_error(path, format!("not readable UTF-8 text: {e}")))?;
    if text.len() as u64 > MAX_TEXT_BYTES {
        return Err(data_error(
            path,
            format!("larger than the limit of {MAX_TEXT_BYTES} bytes"),
        ));
    }
    Ok(text)
}

/// A finite number; `line` is 1-based.
pub(crate) fn number(path: &Path, line: usize, token: &str) -> Result<f64> {
    match token.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(data_error(
            path,
            format!("line {line}: expected a finite number, found `{token}`"),
        )),
    }
}

/// Exactly `N` finite numbers from `tokens`, which must then be exhausted.
pub(crate) fn numbers<'a, const N: usize>(
    path: &Path,
    line: usize,
    tokens: impl Iterator<Item = &'a str>,
) -> Result<[f64; N]> {
    let mut out = [0.0; N];
    let mut count = 0;
    for token in tokens {
        if count < N {
            out[count] = number(path, line, token)?;
        }
        count += 1;
    }
    if count != N {
        return Err(data_error(
            path,
            format!("line {line}: expected {N} numbers, found {count}"),
        ));
    }
    Ok(out)
}

/// The line without a `#` comment and surrounding blanks.
pub(crate) fn strip_comment(line: &str) -> &str {
    line.split_once('#')
        .map_or(line, |(before, _)| before)
        .trim()
}
