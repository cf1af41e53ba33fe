//! Small linear-algebra helpers over nalgebra, kept private to the module.

use nalgebra::{DMatrix, Matrix3, SMatrix, Vector3};

use super::Mat3;

/// Nine unknowns: the entries of a 3x3 matrix, row-major.
pub(crate) const NINE: usize = 9;

/// One row of a homogeneous linear system in the nine entries of a 3x3 matrix.
pub(crate) type Row9 = [f64; NINE];

/// Right singular vectors of a linear system, as columns, sorted by
/// ascending singular value.
pub(crate) struct NullSpace {
    /// Column `k` is the right singular vector with the `k`-th smallest singular value.
    pub vectors: SMatrix<f64, NINE, NINE>,
}

/// The right singular vectors of the system `rows` (any number of rows).
/// More than nine rows are first reduced to the 9x9 `R` of a QR
/// decomposition, which has the same right singular vectors.
/// `None` if the input is not finite or the SVD does not converge.
pub(crate) fn null_space(rows: &[Row9]) -> Option<NullSpace> {
    if rows.iter().flatten().any(|v| !v.is_finite()) {
        return None;
    }
    let square: SMatrix<f64, NINE, NINE> = if rows.len() > NINE {
        let a = DMatrix::from_fn(rows.len(), NINE, |r, c| rows[r][c]);
        let r = a.qr().r();
        SMatrix::<f64, NINE, NINE>::from_fn(|i, j| r[(i, j)])
    } else {
        SMatrix::<f64, NINE, NINE>::from_fn(|i, j| rows.get(i).map_or(0.0, |row| row[j]))
    };
    let svd = square.try_svd(false, true, f64::EPSILON, 0)?;
    let v_t = svd.v_t?;
    let mut order: [usize; NINE] = core::array::from_fn(|i| i);
    order.sort_by(|&a, &b| svd.singular_values[a].total_cmp(&svd.singular_values[b]));
    let vectors = SMatrix::<f64, NINE, NINE>::from_fn(|r, c| v_t[(order[c], r)]);
    Some(NullSpace { vectors })
}

/// The unit vector minimising `|A x|` for the system `rows`, as a 3x3
/// matrix (row-major), or `None` if the system is not finite.
pub(crate) fn least_squares_matrix(rows: &[Row9]) -> Option<Matrix3<f64>> {
    let ns = null_space(rows)?;
    Some(Matrix3::from_fn(|r, c| ns.vectors[(3 * r + c, 0)]))
}

/// Converts an nalgebra matrix into a row-major array.
pub(crate) fn from_na(m: &Matrix3<f64>) -> Mat3 {
    core::array::from_fn(|r| core::array::from_fn(|c| m[(r, c)]))
}

/// Whether every entry is finite.
pub(crate) fn is_finite(m: &Matrix3<f64>) -> bool {
    m.iter().all(|v| v.is_finite())
}

/// `m` scaled to unit Frobenius norm, or `None` if it is zero or not finite.
pub(crate) fn unit_frobenius(m: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let norm = m.norm();
    (norm.is_finite() && norm > 0.0).then(|| m / norm)
}

/// The homogeneous point `[x, y, 1]`.
pub(crate) fn homogeneous(p: &[f64; 2]) -> Vector3<f64> {
    Vector3::new(p[0], p[1], 1.0)
}
