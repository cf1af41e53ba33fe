//! The MAGSAC++ loss and weights (Barath et al., "MAGSAC++, a fast,
//! reliable and accurate robust estimator", CVPR 2020).
//!
//! An inlier's residual `r` is taken as chi-distributed with
//! [`DEGREES_OF_FREEDOM`] degrees of freedom and an unknown noise scale
//! `sigma`, uniform on `(0, sigma_max]`. Marginalising `sigma` out gives the
//! iteratively-reweighted least-squares weight
//! `w(r) = Gamma_upper((nu - 1) / 2, x)` with `x = r^2 / (2 sigma_max^2)`,
//! and the loss whose derivative is `r w(r)`:
//! `rho(r) = sigma_max^2 gamma_lower((nu + 1) / 2, x) + r^2 / 2 w(r)`.
//! Residuals beyond `k sigma_max` ([`CUTOFF_PER_SIGMA`]) are outliers with
//! the constant loss `rho(k sigma_max)`. No single threshold decides which
//! pairs count: a pair's influence fades with its residual.

/// Degrees of freedom of the residual's distribution, as in MAGSAC++ for
/// two-view models (a point pair has four coordinates).
pub(crate) const DEGREES_OF_FREEDOM: u32 = 4;
/// Outlier cutoff in units of `sigma_max`: the 0.99 quantile of the chi
/// distribution with four degrees of freedom.
pub(crate) const CUTOFF_PER_SIGMA: f64 = 3.64;

/// `Gamma(1.5) = sqrt(pi) / 2`.
const GAMMA_3_HALVES: f64 = 0.886_226_925_452_758;
/// `Gamma(2.5) = 3 sqrt(pi) / 4`.
const GAMMA_5_HALVES: f64 = 1.329_340_388_179_137;

// The closed forms below are those of four degrees of freedom.
const _: () = assert!(DEGREES_OF_FREEDOM == 4);

/// Upper incomplete gamma `Gamma(3/2, x)`, for `x >= 0`.
fn upper_gamma_3_halves(x: f64) -> f64 {
    let s = x.sqrt();
    GAMMA_3_HALVES * libm::erfc(s) + s * (-x).exp()
}

/// Lower incomplete gamma `gamma(5/2, x)`, for `x >= 0`
/// (`Gamma(5/2, x) = 3/2 Gamma(3/2, x) + x^(3/2) e^-x`).
fn lower_gamma_5_halves(x: f64) -> f64 {
    let upper = 1.5 * upper_gamma_3_halves(x) + x * x.sqrt() * (-x).exp();
    (GAMMA_5_HALVES - upper).max(0.0)
}

/// The MAGSAC++ loss for one `sigma_max`, on squared residuals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct MagsacLoss {
    /// `2 sigma_max^2`.
    two_sigma_sq: f64,
    /// `sigma_max^2`.
    sigma_sq: f64,
    /// `(k sigma_max)^2`: larger squared residuals are outliers.
    cutoff_sq: f64,
    /// The loss of an outlier, `rho(k sigma_max)`.
    outlier: f64,
}

impl MagsacLoss {
    /// The loss for noise scales up to `sigma_max` (positive and finite; in
    /// the residuals' units).
    pub(crate) fn new(sigma_max: f64) -> Self {
        let sigma_sq = sigma_max * sigma_max;
        let cutoff = CUTOFF_PER_SIGMA * sigma_max;
        let mut loss = Self {
            two_sigma_sq: 2.0 * sigma_sq,
            sigma_sq,
            cutoff_sq: cutoff * cutoff,
            outlier: 0.0,
        };
        loss.outlier = loss.inlier_loss(loss.cutoff_sq);
        loss
    }

    /// `rho` of a squared residual below the cutoff.
    fn inlier_loss(&self, r_sq: f64) -> f64 {
        let x = r_sq / self.two_sigma_sq;
        self.sigma_sq * lower_gamma_5_halves(x) + 0.5 * r_sq * upper_gamma_3_halves(x)
    }

    /// The loss of squared residual `r_sq` (non-finite counts as an outlier).
    pub(crate) fn loss(&self, r_sq: f64) -> f64 {
        if r_sq < self.cutoff_sq {
            self.inlier_loss(r_sq)
        } else {
            self.outlier
        }
    }

    /// The IRLS weight of squared residual `r_sq`: `Gamma(3/2, x)` below the
    /// cutoff, zero beyond (and for non-finite residuals).
    pub(crate) fn weight(&self, r_sq: f64) -> f64 {
        if r_sq < self.cutoff_sq {
            upper_gamma_3_halves(r_sq / self.two_sigma_sq)
        } else {
            0.0
        }
    }

    /// The loss of an outlier.
    #[cfg(test)]
    pub(crate) fn outlier_loss(&self) -> f64 {
        self.outlier
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_forms_match_the_gamma_function_at_zero_and_infinity() {
        assert!((upper_gamma_3_halves(0.0) - GAMMA_3_HALVES).abs() < 1e-12);
        assert!(upper_gamma_3_halves(50.0) < 1e-20);
        assert!(lower_gamma_5_halves(0.0).abs() < 1e-12);
        assert!((lower_gamma_5_halves(50.0) - GAMMA_5_HALVES).abs() < 1e-12);
    }

    #[test]
    fn upper_gamma_matches_numerical_integration() {
        // Gamma(3/2, x) = int_x^inf sqrt(t) e^-t dt, by the midpoint rule.
        for x in [0.1, 0.5, 1.0, 3.0] {
            let (steps, end) = (400_000, 60.0);
            let h = (end - x) / f64::from(steps);
            let sum: f64 = (0..steps)
                .map(|i| {
                    let t = x + (f64::from(i) + 0.5) * h;
                    t.sqrt() * (-t).exp() * h
                })
                .sum();
            assert!((sum - upper_gamma_3_halves(x)).abs() < 1e-7, "x = {x}");
        }
    }

    #[test]
    fn the_loss_derivative_is_r_times_the_weight() {
        let loss = MagsacLoss::new(0.7);
        for r in [0.05, 0.3, 0.7, 1.5, 2.4] {
            let h = 1e-6;
            let d = (loss.loss((r + h) * (r + h)) - loss.loss((r - h) * (r - h))) / (2.0 * h);
            let want = r * loss.weight(r * r);
            assert!((d - want).abs() < 1e-6, "r = {r}: {d} vs {want}");
        }
    }

    #[test]
    fn loss_grows_to_the_outlier_loss_and_weights_fall_to_zero() {
        let loss = MagsacLoss::new(1.0);
        let mut last = -1.0;
        for i in 0..=40 {
            let r = f64::from(i) * 0.1;
            let l = loss.loss(r * r);
            assert!(l >= last && l <= loss.outlier_loss(), "r = {r}");
            last = l;
        }
        assert_eq!(loss.loss(f64::INFINITY), loss.outlier_loss());
        assert_eq!(loss.loss(f64::NAN), loss.outlier_loss());
        assert_eq!(loss.weight(f64::NAN), 0.0);
        assert!(loss.weight(0.0) > loss.weight(1.0) && loss.weight(1.0) > 0.0);
        let cutoff = CUTOFF_PER_SIGMA * CUTOFF_PER_SIGMA;
        assert_eq!(loss.weight(cutoff), 0.0);
        assert!((loss.loss(cutoff * 0.999_999) - loss.outlier_loss()).abs() < 1e-6);
    }
}
