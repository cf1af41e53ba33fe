//! KITTI pose files: one line per frame, the 12 numbers of the 3x4
//! row-major camera-to-world matrix `T_w_cam`.

use std::fmt::Write as _;
use std::path::Path;

use super::text::{data_error, numbers, read_text, strip_comment};
use crate::error::Result;
use crate::geometry::RigidTransform;

/// Numbers per line.
pub const KITTI_VALUES: usize = 12;

/// Reads a KITTI pose file (blank lines and `#` comments are skipped).
///
/// # Errors
/// [`crate::Error::EvalData`] naming the file and line: unreadable, a line
/// without 12 finite numbers, or no pose at all.
pub fn read_kitti_poses(path: &Path) -> Result<Vec<RigidTransform>> {
    parse_kitti_poses(&read_text(path)?, path)
}

/// Parses the text of a KITTI pose file; `origin` names it in errors.
///
/// # Errors
/// As [`read_kitti_poses`], without the file errors.
pub fn parse_kitti_poses(text: &str, origin: &Path) -> Result<Vec<RigidTransform>> {
    let mut poses = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = strip_comment(raw);
        if !line.is_empty() {
            let v: [f64; KITTI_VALUES] = numbers(origin, i + 1, line.split_whitespace())?;
            poses.push(RigidTransform::from_rows(&v));
        }
    }
    if poses.is_empty() {
        return Err(data_error(origin, "no pose in the file"));
    }
    Ok(poses)
}

/// The KITTI text of `poses`, one line each, full precision.
pub fn format_kitti_poses(poses: &[RigidTransform]) -> String {
    let mut out = String::new();
    for p in poses {
        let line: Vec<String> = p.to_rows().iter().map(|v| format!("{v:e}")).collect();
        let _ = writeln!(out, "{}", line.join(" "));
    }
    out
}

/// Writes `poses` as a KITTI pose file.
///
/// # Errors
/// [`crate::Error::EvalData`] if the file cannot be written.
pub fn write_kitti_poses(path: &Path, poses: &[RigidTransform]) -> Result<()> {
    std::fs::write(path, format_kitti_poses(poses)).map_err(|e| data_error(path, e.to_string()))
}
