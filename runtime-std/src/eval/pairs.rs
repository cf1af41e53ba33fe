//! The relative-pose pairs file (LoFTR / MegaDepth-1500 / ScanNet-1500
//! style): one pair per line, whitespace-separated, `#` comments allowed,
//!
//! `path0 path1 rot0 rot1 K0(9) K1(9) T_0to1(16)` = 38 tokens,
//!
//! matrices row-major; `T_0to1` maps camera-0 coordinates to camera 1
//! (`X1 = R X0 + t`); `rot0`/`rot1` are EXIF rotations in quarter turns.
//! Paths are relative to the pairs file's folder, or to a root folder.

use std::path::{Path, PathBuf};

use super::text::{data_error, numbers, read_text, strip_comment};
use super::Mat3;
use crate::error::Result;
use crate::geometry::RigidTransform;

/// Tokens of one line.
pub const TOKENS_PER_PAIR: usize = 38;
/// Largest accepted `|R^T R - I|` entry and `|det R - 1|` of `T_0to1`
/// (poses printed with few digits are still accepted).
pub const ROTATION_TOLERANCE: f64 = 1e-2;
/// Largest accepted deviation of the last row of `T_0to1` from `0 0 0 1`.
const LAST_ROW_TOLERANCE: f64 = 1e-6;
/// Quarter turns in a full turn: valid EXIF rotations are `0 .. 4`.
const QUARTER_TURNS: u32 = 4;

/// One image pair with its cameras and true relative pose.
#[derive(Clone, Debug, PartialEq)]
pub struct PosePair {
    /// Image 0, resolved against the root.
    pub image0: PathBuf,
    /// Image 1, resolved against the root.
    pub image1: PathBuf,
    /// EXIF rotation of image 0 in quarter turns, `0 ..= 3` (0: none).
    pub rot0: u32,
    /// EXIF rotation of image 1 in quarter turns.
    pub rot1: u32,
    /// Intrinsics of camera 0, row-major 3x3.
    pub k0: Mat3,
    /// Intrinsics of camera 1.
    pub k1: Mat3,
    /// Camera 0 to camera 1: `X1 = R X0 + t`.
    pub t_0to1: RigidTransform,
}

/// Reads a pairs file; paths are resolved against `root`, or against the
/// file's folder when `root` is `None`.
///
/// # Errors
/// [`crate::Error::EvalData`] naming the file and line: unreadable file, a
/// line without 38 tokens, a non-finite number, a rotation outside `0 ..= 3`,
/// a camera matrix with a non-positive focal length, a `T_0to1` whose last
/// row is not `0 0 0 1` or whose rotation is not orthonormal, or no pair at all.
pub fn read_pairs(file: &Path, root: Option<&Path>) -> Result<Vec<PosePair>> {
    let text = read_text(file)?;
    let base = match root {
        Some(r) => r.to_path_buf(),
        None => file.parent().map(Path::to_path_buf).unwrap_or_default(),
    };
    parse_pairs(&text, &base, file)
}

/// Parses the text of a pairs file; `origin` names it in errors.
///
/// # Errors
/// As [`read_pairs`], without the file errors.
pub fn parse_pairs(text: &str, root: &Path, origin: &Path) -> Result<Vec<PosePair>> {
    let mut pairs = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = strip_comment(raw);
        if !line.is_empty() {
            pairs.push(parse_line(line, i + 1, root, origin)?);
        }
    }
    if pairs.is_empty() {
        return Err(data_error(origin, "no image pair in the file"));
    }
    Ok(pairs)
}

fn parse_line(line: &str, n: usize, root: &Path, origin: &Path) -> Result<PosePair> {
    let tokens: Vec<&str> = line.split_whitespace().collect();
    if tokens.len() != TOKENS_PER_PAIR {
        return Err(data_error(
            origin,
            format!(
                "line {n}: expected {TOKENS_PER_PAIR} tokens (path0 path1 rot0 rot1 K0(9) K1(9) \
                 T_0to1(16)), found {}",
                tokens.len()
            ),
        ));
    }
    let rot = |token: &str| match token.parse::<u32>() {
        Ok(r) if r < QUARTER_TURNS => Ok(r),
        _ => Err(data_error(
            origin,
            format!("line {n}: rotation must be 0, 1, 2 or 3 quarter turns, found `{token}`"),
        )),
    };
    let k0 = camera(
        origin,
        n,
        numbers::<9>(origin, n, tokens[4..13].iter().copied())?,
    )?;
    let k1 = camera(
        origin,
        n,
        numbers::<9>(origin, n, tokens[13..22].iter().copied())?,
    )?;
    let t = numbers::<16>(origin, n, tokens[22..].iter().copied())?;
    Ok(PosePair {
        image0: root.join(tokens[0]),
        image1: root.join(tokens[1]),
        rot0: rot(tokens[2])?,
        rot1: rot(tokens[3])?,
        k0,
        k1,
        t_0to1: transform(origin, n, &t)?,
    })
}

fn camera(origin: &Path, n: usize, v: [f64; 9]) -> Result<Mat3> {
    if !(v[0] > 0.0 && v[4] > 0.0) {
        return Err(data_error(
            origin,
            format!(
                "line {n}: camera matrix needs positive focal lengths fx (K[0]) and fy (K[4]), \
                 found {} and {}",
                v[0], v[4]
            ),
        ));
    }
    Ok([[v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]]])
}

fn transform(origin: &Path, n: usize, v: &[f64; 16]) -> Result<RigidTransform> {
    let last = [v[12], v[13], v[14], v[15] - 1.0];
    if last.iter().any(|x| x.abs() > LAST_ROW_TOLERANCE) {
        return Err(data_error(
            origin,
            format!("line {n}: the last row of T_0to1 must be 0 0 0 1"),
        ));
    }
    let mut rows = [0.0; 12];
    rows.copy_from_slice(&v[..12]);
    let t = RigidTransform::from_rows(&rows);
    let defect = t.rotation_defect();
    if defect > ROTATION_TOLERANCE {
        return Err(data_error(
            origin,
            format!(
                "line {n}: the rotation of T_0to1 is not orthonormal with det 1 \
                 (defect {defect:.3e} > {ROTATION_TOLERANCE:e})"
            ),
        ));
    }
    Ok(t)
}

/// One pairs-file line for two images with no EXIF rotation, paths as given
/// (the writer of test sets and local sets).
pub fn format_pair(
    path0: &str,
    path1: &str,
    k0: &Mat3,
    k1: &Mat3,
    t_0to1: &RigidTransform,
) -> String {
    let mut tokens = vec![path0.to_string(), path1.to_string(), "0".into(), "0".into()];
    let rows = t_0to1.to_rows();
    let numbers = k0
        .iter()
        .flatten()
        .chain(k1.iter().flatten())
        .chain(&rows)
        .chain(&[0.0, 0.0, 0.0, 1.0]);
    tokens.extend(numbers.map(|v| format!("{v:e}")));
    tokens.join(" ")
}
