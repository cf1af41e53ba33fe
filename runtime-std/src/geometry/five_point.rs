//! The minimal 5-point solver for the essential matrix (Stewenius, Engels,
//! Nister, "Recent developments on direct relative orientation", 2006).
//!
//! The five epipolar constraints leave a 4-dimensional null space
//! `E = x X + y Y + z Z + W`. The ten cubic constraints `det(E) = 0` and
//! `2 E E^T E - trace(E E^T) E = 0` are reduced by Gauss-Jordan elimination
//! on their ten cubic monomials; the rest gives the 10x10 action matrix of
//! multiplication by `x` on the basis `x^2, xy, y^2, xz, yz, z^2, x, y, z, 1`,
//! whose real eigenvectors are the (up to ten) solutions.

use nalgebra::{Matrix3, SMatrix};

use super::fundamental::epipolar_row;
use super::linalg::{null_space, unit_frobenius, Row9};
use super::Point2;

/// Points in a minimal sample.
pub(crate) const SAMPLE_SIZE: usize = 5;
/// Monomials of degree at most 3 in `x, y, z`.
const MONOMIALS: usize = 20;
/// The ten cubic monomials come first, then the quotient basis.
const CUBICS: usize = 10;
/// Size of the quotient basis (and the most solutions).
const BASIS: usize = 10;
/// Eigenvalues with a larger relative imaginary part are complex solutions.
const MAX_IMAGINARY: f64 = 1e-8;
/// Below this `|1|`-entry of an eigenvector the solution lies at infinity.
const MIN_HOMOGENEOUS: f64 = 1e-12;

/// Exponents `(x, y, z)` of the monomials, in column order: cubics
/// `x^3, x^2y, xy^2, y^3, x^2z, xyz, y^2z, xz^2, yz^2, z^3`, then the basis
/// `x^2, xy, y^2, xz, yz, z^2, x, y, z, 1`.
const EXPONENTS: [[u8; 3]; MONOMIALS] = [
    [3, 0, 0],
    [2, 1, 0],
    [1, 2, 0],
    [0, 3, 0],
    [2, 0, 1],
    [1, 1, 1],
    [0, 2, 1],
    [1, 0, 2],
    [0, 1, 2],
    [0, 0, 3],
    [2, 0, 0],
    [1, 1, 0],
    [0, 2, 0],
    [1, 0, 1],
    [0, 1, 1],
    [0, 0, 2],
    [1, 0, 0],
    [0, 1, 0],
    [0, 0, 1],
    [0, 0, 0],
];

/// Column of `x^a y^b z^c` in [`EXPONENTS`], or `MONOMIALS` if the degree exceeds 3.
const fn column(a: u8, b: u8, c: u8) -> usize {
    let mut k = 0;
    while k < MONOMIALS {
        let e = EXPONENTS[k];
        if e[0] == a && e[1] == b && e[2] == c {
            return k;
        }
        k += 1;
    }
    MONOMIALS
}

/// Positions of `x, y, z, 1` (degree-1 terms).
const X: usize = column(1, 0, 0);
const Y: usize = column(0, 1, 0);
const Z: usize = column(0, 0, 1);
const ONE: usize = column(0, 0, 0);

/// A polynomial of degree at most 3 in `x, y, z`.
type Poly = [f64; MONOMIALS];

/// Product of two polynomials; terms above degree 3 (which the constraints
/// never produce) are dropped.
fn mul(a: &Poly, b: &Poly) -> Poly {
    let mut out = [0.0; MONOMIALS];
    for (i, &ca) in a.iter().enumerate() {
        if ca == 0.0 {
            continue;
        }
        for (j, &cb) in b.iter().enumerate() {
            if cb == 0.0 {
                continue;
            }
            let (ea, eb) = (EXPONENTS[i], EXPONENTS[j]);
            let k = column(ea[0] + eb[0], ea[1] + eb[1], ea[2] + eb[2]);
            if let Some(slot) = out.get_mut(k) {
                *slot += ca * cb;
            }
        }
    }
    out
}

fn add(a: &Poly, b: &Poly) -> Poly {
    core::array::from_fn(|k| a[k] + b[k])
}

fn sub(a: &Poly, b: &Poly) -> Poly {
    core::array::from_fn(|k| a[k] - b[k])
}

fn scale(a: &Poly, s: f64) -> Poly {
    core::array::from_fn(|k| a[k] * s)
}

/// The ten cubic constraints on `(x, y, z)` for `E = x X + y Y + z Z + W`
/// (each a row-major 3x3 matrix as 9 entries).
fn constraints(basis: &[[f64; 9]; 4]) -> [Poly; 10] {
    let e: [[Poly; 3]; 3] = core::array::from_fn(|r| {
        core::array::from_fn(|c| {
            let k = 3 * r + c;
            let mut p = [0.0; MONOMIALS];
            p[X] = basis[0][k];
            p[Y] = basis[1][k];
            p[Z] = basis[2][k];
            p[ONE] = basis[3][k];
            p
        })
    });
    let eet: [[Poly; 3]; 3] = core::array::from_fn(|r| {
        core::array::from_fn(|c| {
            (0..3).fold([0.0; MONOMIALS], |acc, k| {
                add(&acc, &mul(&e[r][k], &e[c][k]))
            })
        })
    });
    let trace = add(&add(&eet[0][0], &eet[1][1]), &eet[2][2]);
    let mut out = [[0.0; MONOMIALS]; 10];
    for r in 0..3 {
        for c in 0..3 {
            let eete = (0..3).fold([0.0; MONOMIALS], |acc, k| {
                add(&acc, &mul(&eet[r][k], &e[k][c]))
            });
            out[3 * r + c] = sub(&scale(&eete, 2.0), &mul(&trace, &e[r][c]));
        }
    }
    let minor = |a: usize, b: usize, c: usize, d: usize| {
        sub(&mul(&e[1][a], &e[2][b]), &mul(&e[1][c], &e[2][d]))
    };
    let det = add(
        &sub(
            &mul(&e[0][0], &minor(1, 2, 2, 1)),
            &mul(&e[0][1], &minor(0, 2, 2, 0)),
        ),
        &mul(&e[0][2], &minor(0, 1, 1, 0)),
    );
    out[9] = det;
    out
}

/// Rows of the action matrix of `x`: which cubic (by column) `x` times each
/// basis monomial is, or which basis monomial it stays.
enum Times {
    Cubic(usize),
    Basis(usize),
}

/// `x * b_i` for the basis `x^2, xy, y^2, xz, yz, z^2, x, y, z, 1`.
const ACTION: [Times; BASIS] = [
    Times::Cubic(column(3, 0, 0)),
    Times::Cubic(column(2, 1, 0)),
    Times::Cubic(column(1, 2, 0)),
    Times::Cubic(column(2, 0, 1)),
    Times::Cubic(column(1, 1, 1)),
    Times::Cubic(column(1, 0, 2)),
    Times::Basis(column(2, 0, 0) - CUBICS),
    Times::Basis(column(1, 1, 0) - CUBICS),
    Times::Basis(column(1, 0, 1) - CUBICS),
    Times::Basis(column(1, 0, 0) - CUBICS),
];

/// All essential matrices through five normalized correspondences
/// (`q1^T E q0 = 0`), each with unit Frobenius norm. Pushes nothing for a
/// degenerate sample.
pub(crate) fn solve(
    q0: &[Point2; SAMPLE_SIZE],
    q1: &[Point2; SAMPLE_SIZE],
    out: &mut Vec<Matrix3<f64>>,
) {
    let rows: [Row9; SAMPLE_SIZE] = core::array::from_fn(|k| epipolar_row(&q0[k], &q1[k]));
    let Some(ns) = null_space(&rows) else {
        return;
    };
    let basis: [[f64; 9]; 4] =
        core::array::from_fn(|k| core::array::from_fn(|i| ns.vectors[(i, k)]));
    let polys = constraints(&basis);
    let lhs = SMatrix::<f64, CUBICS, CUBICS>::from_fn(|r, c| polys[r][c]);
    let rhs = SMatrix::<f64, CUBICS, BASIS>::from_fn(|r, c| polys[r][CUBICS + c]);
    let Some(g) = lhs.lu().solve(&rhs) else {
        return;
    };
    if g.iter().any(|v| !v.is_finite()) {
        return;
    }
    let action = SMatrix::<f64, BASIS, BASIS>::from_fn(|r, c| match ACTION[r] {
        Times::Cubic(k) => -g[(k, c)],
        Times::Basis(k) => f64::from(u8::from(k == c)),
    });
    for lambda in action.complex_eigenvalues().iter() {
        if lambda.im.abs() > MAX_IMAGINARY * (1.0 + lambda.re.abs()) {
            continue;
        }
        let shifted = action - SMatrix::<f64, BASIS, BASIS>::identity() * lambda.re;
        let Some(svd) = shifted.try_svd(false, true, f64::EPSILON, 0) else {
            continue;
        };
        let Some(v_t) = svd.v_t else {
            continue;
        };
        let smallest = svd.singular_values.imin();
        let v = v_t.row(smallest);
        let w = v[BASIS - 1];
        if w.abs() < MIN_HOMOGENEOUS {
            continue;
        }
        let (x, y, z) = (v[X - CUBICS] / w, v[Y - CUBICS] / w, v[Z - CUBICS] / w);
        let e = Matrix3::from_fn(|r, c| {
            let k = 3 * r + c;
            x * basis[0][k] + y * basis[1][k] + z * basis[2][k] + basis[3][k]
        });
        out.extend(unit_frobenius(&e));
    }
}
