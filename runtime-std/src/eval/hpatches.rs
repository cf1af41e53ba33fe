//! The HPatches sequence layout: `DIR/<seq>/` with `seq` starting `i_`
//! (illumination) or `v_` (viewpoint), images `1.ppm` .. `6.ppm` (or `.png`,
//! `.jpg`, `.jpeg` with the same stem) and `H_1_k`, a 3x3 row-major text
//! matrix mapping image-1 pixels to image-k pixels.

use std::path::{Path, PathBuf};

use super::text::{data_error, numbers, read_text};
use super::Mat3;
use crate::error::Result;

/// Image extensions tried for each stem, in this order.
pub const IMAGE_EXTENSIONS: [&str; 4] = ["ppm", "png", "jpg", "jpeg"];
/// The target images of a sequence: 2 ..= 6.
pub const TARGET_INDICES: std::ops::RangeInclusive<usize> = 2..=6;
/// Stem of the reference image.
const REFERENCE_STEM: &str = "1";

/// Illumination or viewpoint change, from the sequence name's prefix.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SequenceKind {
    /// `i_*`: the same view under changing light.
    Illumination,
    /// `v_*`: a planar scene seen from changing viewpoints.
    Viewpoint,
}

impl SequenceKind {
    /// Both kinds, illumination first.
    pub const ALL: [Self; 2] = [Self::Illumination, Self::Viewpoint];

    /// The kind of a sequence folder name, `None` for other names.
    pub fn from_name(name: &str) -> Option<Self> {
        if name.starts_with("i_") {
            Some(Self::Illumination)
        } else if name.starts_with("v_") {
            Some(Self::Viewpoint)
        } else {
            None
        }
    }

    /// `"illumination"` or `"viewpoint"`.
    pub fn label(self) -> &'static str {
        match self {
            Self::Illumination => "illumination",
            Self::Viewpoint => "viewpoint",
        }
    }
}

/// Image 1 of a sequence against image `index`, with the true homography.
#[derive(Clone, Debug, PartialEq)]
pub struct HomographyPair {
    /// `k` in 2 ..= 6.
    pub index: usize,
    /// The image `k` file.
    pub image: PathBuf,
    /// `H_1_k`: maps image-1 pixels to image-k pixels.
    pub h_gt: Mat3,
}

/// One sequence folder.
#[derive(Clone, Debug, PartialEq)]
pub struct Sequence {
    /// Folder name, e.g. `v_graffiti`.
    pub name: String,
    /// From the name's prefix.
    pub kind: SequenceKind,
    /// The image `1` file.
    pub reference: PathBuf,
    /// Every `k` with both an image and `H_1_k`, in increasing `k`.
    pub pairs: Vec<HomographyPair>,
}

/// Reads every `i_*` / `v_*` folder of `dir`, sorted by name; other entries
/// are ignored.
///
/// # Errors
/// [`crate::Error::EvalData`] if `dir` cannot be listed, holds no sequence,
/// a sequence has no image 1, or an `H_1_k` is not 9 finite numbers.
pub fn read_hpatches(dir: &Path) -> Result<Vec<Sequence>> {
    let entries = std::fs::read_dir(dir).map_err(|e| data_error(dir, e.to_string()))?;
    let mut folders = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| data_error(dir, e.to_string()))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if let Some(kind) = SequenceKind::from_name(&name) {
            if entry.path().is_dir() {
                folders.push((name, kind, entry.path()));
            }
        }
    }
    if folders.is_empty() {
        return Err(data_error(
            dir,
            "no HPatches sequence: expected folders named i_* or v_*",
        ));
    }
    folders.sort();
    folders
        .into_iter()
        .map(|(name, kind, path)| read_sequence(name, kind, &path))
        .collect()
}

fn read_sequence(name: String, kind: SequenceKind, dir: &Path) -> Result<Sequence> {
    let reference = find_image(dir, REFERENCE_STEM).ok_or_else(|| {
        data_error(
            dir,
            format!("no image 1: expected 1.{{{}}}", IMAGE_EXTENSIONS.join(",")),
        )
    })?;
    let mut pairs = Vec::new();
    for index in TARGET_INDICES {
        let h_path = dir.join(format!("H_1_{index}"));
        let Some(image) = find_image(dir, &index.to_string()) else {
            continue;
        };
        if !h_path.is_file() {
            continue;
        }
        pairs.push(HomographyPair {
            index,
            image,
            h_gt: read_matrix(&h_path)?,
        });
    }
    Ok(Sequence {
        name,
        kind,
        reference,
        pairs,
    })
}

/// The first `stem.ext` that exists, trying [`IMAGE_EXTENSIONS`] in order.
fn find_image(dir: &Path, stem: &str) -> Option<PathBuf> {
    IMAGE_EXTENSIONS
        .iter()
        .map(|ext| dir.join(format!("{stem}.{ext}")))
        .find(|p| p.is_file())
}

/// A 3x3 row-major matrix: 9 whitespace-separated finite numbers.
///
/// # Errors
/// [`crate::Error::EvalData`] if the file cannot be read or does not hold
/// exactly 9 finite numbers.
pub fn read_matrix(path: &Path) -> Result<Mat3> {
    let text = read_text(path)?;
    let v: [f64; 9] = numbers(path, 1, text.split_whitespace())?;
    Ok([[v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]]])
}

/// Writes `h` in the `H_1_k` format (one row per line).
///
/// # Errors
/// [`crate::Error::EvalData`] if the file cannot be written.
pub fn write_matrix(path: &Path, h: &Mat3) -> Result<()> {
    let text: String = h
        .iter()
        .map(|row| format!("{:e} {:e} {:e}\n", row[0], row[1], row[2]))
        .collect();
    std::fs::write(path, text).map_err(|e| data_error(path, e.to_string()))
}
