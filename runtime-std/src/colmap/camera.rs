//! Camera models of a COLMAP database and their parameters.

use super::COLMAP_PIXEL_OFFSET;
use crate::geometry::Intrinsics;

/// COLMAP's default focal length, as a multiple of the longer image side,
/// when nothing is known about the camera.
pub const DEFAULT_FOCAL_FACTOR: f64 = 1.2;

/// The camera models written (COLMAP's model ids).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum CameraModel {
    /// `f, cx, cy, k`: one focal length and one radial distortion term.
    SimpleRadial,
    /// `fx, fy, cx, cy`: no distortion.
    Pinhole,
}

impl CameraModel {
    /// COLMAP's `CameraModelId` of the model.
    pub const fn id(self) -> i64 {
        match self {
            CameraModel::Pinhole => 1,
            CameraModel::SimpleRadial => 2,
        }
    }
}

/// A camera: model, image size and parameters in COLMAP's pixel convention.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// The model.
    pub model: CameraModel,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// The model's parameters, in COLMAP's order and pixel convention.
    pub params: Vec<f64>,
    /// Whether the focal length is known (COLMAP's `prior_focal_length`):
    /// the mapper then trusts it from the start.
    pub known_focal: bool,
}

impl Camera {
    /// COLMAP's guess for an unknown camera: simple radial, focal length
    /// [`DEFAULT_FOCAL_FACTOR`] times the longer side, principal point at the
    /// image centre, no distortion.
    pub fn default_for(width: u32, height: u32) -> Self {
        let f = DEFAULT_FOCAL_FACTOR * f64::from(width.max(height));
        Self {
            model: CameraModel::SimpleRadial,
            width,
            height,
            params: vec![f, f64::from(width) / 2.0, f64::from(height) / 2.0, 0.0],
            known_focal: false,
        }
    }

    /// A pinhole camera of known intrinsics `k`, given in liftfeat's (and
    /// OpenCV's) convention where integer pixel coordinates are pixel
    /// centres; the principal point is moved to COLMAP's convention.
    pub fn pinhole(width: u32, height: u32, k: &Intrinsics) -> Self {
        Self {
            model: CameraModel::Pinhole,
            width,
            height,
            params: vec![
                k.fx,
                k.fy,
                k.cx + COLMAP_PIXEL_OFFSET,
                k.cy + COLMAP_PIXEL_OFFSET,
            ],
            known_focal: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_camera_is_colmaps_guess() {
        let c = Camera::default_for(320, 240);
        assert_eq!(c.model.id(), 2);
        assert_eq!(c.params, vec![384.0, 160.0, 120.0, 0.0]);
        assert!(!c.known_focal);
    }

    #[test]
    fn a_known_principal_point_moves_by_half_a_pixel() {
        let c = Camera::pinhole(320, 240, &Intrinsics::new(300.0, 301.0, 159.5, 119.5));
        assert_eq!(c.model.id(), 1);
        assert_eq!(c.params, vec![300.0, 301.0, 160.0, 120.0]);
        assert!(c.known_focal);
    }
}
