//! [`RigidTransform`]: a rotation and a translation in plain arrays, the
//! pose type of the pairs file, the KITTI pose files and the trajectory metrics.

use super::Mat3;

/// Degrees per radian.
pub(crate) const DEG_PER_RAD: f64 = 180.0 / std::f64::consts::PI;

/// `x' = r x + t`. As a camera pose `T_w_cam` it maps camera coordinates to
/// world coordinates; as `T_0to1` it maps camera-0 coordinates to camera 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidTransform {
    /// Rotation, row-major.
    pub r: Mat3,
    /// Translation.
    pub t: [f64; 3],
}

impl Default for RigidTransform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl RigidTransform {
    /// No rotation, no translation.
    pub const IDENTITY: Self = Self {
        r: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        t: [0.0; 3],
    };

    /// A transform from its rotation and translation.
    pub const fn new(r: Mat3, t: [f64; 3]) -> Self {
        Self { r, t }
    }

    /// The inverse: `x = r^T (x' - t)`.
    pub fn inverse(&self) -> Self {
        let rt = transpose(&self.r);
        let t = mat_vec(&rt, &self.t);
        Self::new(rt, [-t[0], -t[1], -t[2]])
    }

    /// `self * other`: first `other`, then `self`.
    pub fn compose(&self, other: &Self) -> Self {
        let t = mat_vec(&self.r, &other.t);
        Self::new(
            mat_mul(&self.r, &other.r),
            [t[0] + self.t[0], t[1] + self.t[1], t[2] + self.t[2]],
        )
    }

    /// Maps a point.
    pub fn apply(&self, p: &[f64; 3]) -> [f64; 3] {
        let q = mat_vec(&self.r, p);
        [q[0] + self.t[0], q[1] + self.t[1], q[2] + self.t[2]]
    }

    /// Angle of the rotation in degrees, in `[0, 180]`.
    pub fn rotation_angle_deg(&self) -> f64 {
        rotation_angle_deg(&self.r)
    }

    /// Length of the translation.
    pub fn translation_norm(&self) -> f64 {
        norm(&self.t)
    }

    /// Whether every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.r
            .iter()
            .flatten()
            .chain(&self.t)
            .all(|v| v.is_finite())
    }

    /// The 3x4 matrix `[r | t]`, row-major (the KITTI line).
    pub fn to_rows(&self) -> [f64; 12] {
        let mut out = [0.0; 12];
        for (i, row) in self.r.iter().enumerate() {
            out[i * 4..i * 4 + 3].copy_from_slice(row);
            out[i * 4 + 3] = self.t[i];
        }
        out
    }

    /// From a 3x4 matrix `[r | t]`, row-major (the KITTI line).
    pub fn from_rows(v: &[f64; 12]) -> Self {
        let row = |i: usize| [v[i * 4], v[i * 4 + 1], v[i * 4 + 2]];
        Self::new([row(0), row(1), row(2)], [v[3], v[7], v[11]])
    }

    /// Largest entry of `|r^T r - I|` and `|det r - 1|`: 0 for an exact rotation.
    pub fn rotation_defect(&self) -> f64 {
        let rtr = mat_mul(&transpose(&self.r), &self.r);
        let mut worst = (det(&self.r) - 1.0).abs();
        for (i, row) in rtr.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                let id = if i == j { 1.0 } else { 0.0 };
                worst = worst.max((v - id).abs());
            }
        }
        worst
    }
}

/// Angle of a rotation matrix in degrees, `acos((trace - 1) / 2)` with the
/// cosine clamped to `[-1, 1]`; NaN entries give NaN.
pub fn rotation_angle_deg(r: &Mat3) -> f64 {
    let cos = (r[0][0] + r[1][1] + r[2][2] - 1.0) / 2.0;
    cos.clamp(-1.0, 1.0).acos() * DEG_PER_RAD
}

/// `a^T`.
pub(crate) fn transpose(a: &Mat3) -> Mat3 {
    let mut out = [[0.0; 3]; 3];
    for (i, row) in a.iter().enumerate() {
        for (j, v) in row.iter().enumerate() {
            out[j][i] = *v;
        }
    }
    out
}

/// `a b`.
pub(crate) fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    out
}

/// `a v`.
pub(crate) fn mat_vec(a: &Mat3, v: &[f64; 3]) -> [f64; 3] {
    a.map(|row| row[0] * v[0] + row[1] * v[1] + row[2] * v[2])
}

/// Euclidean length.
pub(crate) fn norm(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Determinant.
fn det(a: &Mat3) -> f64 {
    a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
        - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rotation by `deg` degrees about the y axis.
    fn rot_y(deg: f64) -> Mat3 {
        let (s, c) = (deg / DEG_PER_RAD).sin_cos();
        [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
    }

    #[test]
    fn inverse_undoes_the_transform() {
        let a = RigidTransform::new(rot_y(30.0), [1.0, -2.0, 3.0]);
        let p = [0.5, 0.25, -4.0];
        let back = a.inverse().apply(&a.apply(&p));
        for (x, y) in back.iter().zip(&p) {
            assert!((x - y).abs() < 1e-12, "{back:?}");
        }
        assert!(a.rotation_defect() < 1e-12);
    }

    #[test]
    fn composed_rotations_add_their_angles() {
        let a = RigidTransform::new(rot_y(30.0), [1.0, 0.0, 0.0]);
        let b = RigidTransform::new(rot_y(15.0), [0.0, 0.0, 2.0]);
        let ab = a.compose(&b);
        assert!((ab.rotation_angle_deg() - 45.0).abs() < 1e-9);
        assert_eq!(ab.apply(&[0.0; 3]), a.apply(&b.apply(&[0.0; 3])));
    }

    #[test]
    fn rows_round_trip() {
        let a = RigidTransform::new(rot_y(10.0), [1.0, 2.0, 3.0]);
        assert_eq!(RigidTransform::from_rows(&a.to_rows()), a);
        assert_eq!(a.to_rows()[3], 1.0);
        assert_eq!(a.to_rows()[11], 3.0);
    }
}
