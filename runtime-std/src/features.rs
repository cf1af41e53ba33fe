//! The features of one image: keypoints, descriptors (f32 and int8), normals.

use liftfeat_core::view::GridSize;
use liftfeat_core::{Keypoint, DESCRIPTOR_DIM, NORMAL_CHANNELS};

/// Why a frame has no keypoints ([`Features::empty_reason`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum EmptyReason {
    /// Every pixel has the same gray value: there is no structure to detect,
    /// and the network (whose instance normalisation maps any constant image
    /// to the same input) is not run.
    UniformImage,
    /// A side is shorter than [`crate::extract::MIN_IMAGE_SIDE`] pixels (one
    /// network cell): no cell of the image holds a keypoint. The network is not run.
    TooSmall,
    /// The network ran and no pixel scored above the threshold.
    NoneAboveThreshold,
}

impl std::fmt::Display for EmptyReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            EmptyReason::UniformImage => "uniform image",
            EmptyReason::TooSmall => "image side below 8 pixels",
            EmptyReason::NoneAboveThreshold => "no score above the threshold",
        })
    }
}

/// Keypoints with their descriptors and normals, in pixels of the original
/// image. Reuse one value with [`crate::Extractor::extract_into`]: its
/// buffers keep their capacity, so later frames of the same size allocate nothing.
#[derive(Clone, Debug, Default)]
pub struct Features {
    /// Capacity-sized buffers; only the first `len` entries are valid.
    pub(crate) keypoints: Vec<Keypoint>,
    pub(crate) descriptors: Vec<f32>,
    pub(crate) descriptors_i8: Vec<i8>,
    pub(crate) normals: Vec<f32>,
    pub(crate) len: usize,
    pub(crate) image: GridSize,
    /// Keypoints that passed threshold and NMS, before any top-k cut.
    pub(crate) detected: usize,
    pub(crate) empty: Option<EmptyReason>,
}

impl Features {
    /// An empty set with no buffers yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of keypoints.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are no keypoints.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Keypoints that passed the threshold and NMS before the top-k cut:
    /// equal to [`Features::len`] unless [`Features::truncated`].
    pub fn detected(&self) -> usize {
        self.detected
    }

    /// Whether top-k dropped keypoints (`detected() > len()`).
    pub fn truncated(&self) -> bool {
        self.detected > self.len
    }

    /// Why there are no keypoints (`None` when there are some).
    pub fn empty_reason(&self) -> Option<EmptyReason> {
        self.empty
    }

    /// Size of the image the features come from (original pixels).
    pub fn image_size(&self) -> GridSize {
        self.image
    }

    /// Keypoints: `x`, `y` in original image pixels, `score` in `(0, 1]`.
    pub fn keypoints(&self) -> &[Keypoint] {
        &self.keypoints[..self.len]
    }

    /// Unit f32 descriptors, row-major `len() x 64`.
    pub fn descriptors(&self) -> &[f32] {
        &self.descriptors[..self.len * DESCRIPTOR_DIM]
    }

    /// The descriptor of keypoint `i`, or `None` if out of range.
    pub fn descriptor(&self, i: usize) -> Option<&[f32]> {
        self.descriptors().chunks_exact(DESCRIPTOR_DIM).nth(i)
    }

    /// int8 descriptors, `round(clamp(v, -1, 1) * 127)`, row-major `len() x 64`.
    pub fn descriptors_i8(&self) -> &[i8] {
        &self.descriptors_i8[..self.len * DESCRIPTOR_DIM]
    }

    /// Unit surface normals at the keypoints, row-major `len() x 3` (x, y, z).
    pub fn normals(&self) -> &[f32] {
        &self.normals[..self.len * NORMAL_CHANNELS]
    }

    /// No keypoints, for an image of size `image`.
    pub(crate) fn clear(&mut self, image: GridSize) {
        self.len = 0;
        self.detected = 0;
        self.empty = None;
        self.image = image;
    }

    /// Makes every buffer hold `capacity` keypoints and clears the set.
    /// Allocates only when the capacity grows.
    pub(crate) fn prepare(&mut self, capacity: usize, image: GridSize) {
        self.clear(image);
        if self.keypoints.len() < capacity {
            self.keypoints.resize(capacity, Keypoint::default());
            self.descriptors.resize(capacity * DESCRIPTOR_DIM, 0.0);
            self.descriptors_i8.resize(capacity * DESCRIPTOR_DIM, 0);
            self.normals.resize(capacity * NORMAL_CHANNELS, 0.0);
        }
    }
}

/// Equal when the valid parts are equal (spare capacity is ignored).
impl PartialEq for Features {
    fn eq(&self, other: &Self) -> bool {
        self.image == other.image
            && self.detected == other.detected
            && self.empty == other.empty
            && self.keypoints() == other.keypoints()
            && self.descriptors() == other.descriptors()
            && self.descriptors_i8() == other.descriptors_i8()
            && self.normals() == other.normals()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equality_ignores_spare_capacity() {
        let mut a = Features::new();
        let mut b = Features::new();
        a.prepare(4, GridSize::new(2, 2));
        b.prepare(1, GridSize::new(2, 2));
        a.descriptors[DESCRIPTOR_DIM] = 1.0;
        assert_eq!(a, b);
        a.len = 1;
        b.len = 1;
        b.keypoints[0].score = 0.5;
        assert_ne!(a, b);
    }
}
