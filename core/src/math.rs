//! The two transcendental functions the kernels need.
//!
//! With the `std` feature these are the platform's exact `f32::exp` and
//! `f32::sqrt`. Without it:
//! - `exp` is micromath's; measured max relative error 2.4e-3 on softmax
//!   scores (see the `detect_math_effect` test and the crate README);
//! - `sqrt` starts from micromath's estimate (measured up to about 6 % off)
//!   and is refined with `SQRT_NEWTON_STEPS` (3) Newton steps, each of which
//!   squares the relative error (6e-2, 2e-3, 2e-6, then f32 rounding), so the
//!   result is within a few ulp of the exact root (tested in `tests/math.rs`).

/// Newton-Raphson refinements of micromath's square-root estimate.
#[cfg(not(feature = "std"))]
pub const SQRT_NEWTON_STEPS: usize = 3;

/// e^x.
#[inline]
pub fn exp(x: f32) -> f32 {
    #[cfg(feature = "std")]
    {
        x.exp()
    }
    #[cfg(not(feature = "std"))]
    {
        micromath::F32Ext::exp(x)
    }
}

/// Square root of a non-negative number; NaN for negative input.
#[inline]
pub fn sqrt(x: f32) -> f32 {
    #[cfg(feature = "std")]
    {
        x.sqrt()
    }
    #[cfg(not(feature = "std"))]
    {
        if x <= 0.0 || !x.is_finite() {
            return if x == 0.0 || x == f32::INFINITY {
                x
            } else {
                f32::NAN
            };
        }
        let mut y = micromath::F32Ext::sqrt(x);
        for _ in 0..SQRT_NEWTON_STEPS {
            y = 0.5 * (y + x / y);
        }
        y
    }
}
