//! [`Intrinsics`]: a pinhole camera without distortion.

use super::{Mat3, Point2};
use crate::error::{Error, Result};

/// Pinhole intrinsics in pixels: focal lengths and principal point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
}

impl Intrinsics {
    /// Intrinsics from focal lengths and principal point.
    pub const fn new(fx: f64, fy: f64, cx: f64, cy: f64) -> Self {
        Self { fx, fy, cx, cy }
    }

    /// The camera matrix `K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`.
    pub const fn matrix(&self) -> Mat3 {
        [
            [self.fx, 0.0, self.cx],
            [0.0, self.fy, self.cy],
            [0.0, 0.0, 1.0],
        ]
    }

    /// Reads `fx`, `fy`, `cx`, `cy` from a camera matrix. The skew `k[0][1]`
    /// and the last row are ignored.
    pub const fn from_matrix(k: &Mat3) -> Self {
        Self::new(k[0][0], k[1][1], k[0][2], k[1][2])
    }

    /// Mean of the two focal lengths.
    pub fn mean_focal(&self) -> f64 {
        0.5 * (self.fx + self.fy)
    }

    /// Checks that the focal lengths are positive and finite and the
    /// principal point is finite.
    ///
    /// # Errors
    /// [`Error::Geometry`] naming `which` camera otherwise.
    pub fn validate(&self, which: &str) -> Result<()> {
        let focal_ok = |f: f64| f.is_finite() && f > 0.0;
        if !(focal_ok(self.fx) && focal_ok(self.fy)) {
            return Err(Error::Geometry(format!(
                "intrinsics of {which}: focal lengths must be positive and finite, found fx={} fy={}",
                self.fx, self.fy
            )));
        }
        if !(self.cx.is_finite() && self.cy.is_finite()) {
            return Err(Error::Geometry(format!(
                "intrinsics of {which}: principal point must be finite, found ({}, {})",
                self.cx, self.cy
            )));
        }
        Ok(())
    }

    /// The normalized image coordinates `K^-1 [x, y, 1]` of a pixel (first two).
    pub fn normalize(&self, p: &Point2) -> Point2 {
        [(p[0] - self.cx) / self.fx, (p[1] - self.cy) / self.fy]
    }
}
