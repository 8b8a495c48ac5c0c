//! What every ratio estimator gives: the ratio `a = lambda / m`, its
//! variance and the fit behind it. Its own file, so that the estimators
//! and the module that runs them all do not import each other.

use nalgebra::Matrix3;

/// An estimate of the ratio `a = lambda / m` from one dataset or window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RatioEstimate {
    /// The ratio, 1/s.
    pub a: f64,
    /// Its variance, 1/s^2.
    pub var_a: f64,
    /// `(alpha1, alpha2, beta1)` as fitted, before the projection of eq. 10.
    pub theta: [f64; 3],
    /// Covariance of `theta`.
    pub cov_theta: Matrix3<f64>,
    /// Variance of the (prefiltered) equation error.
    pub residual_var: f64,
    /// Weighted misfit of eq. 10 at the optimum (about 2 when the model fits).
    pub misfit: f64,
    /// Samples used.
    pub samples: usize,
}

impl RatioEstimate {
    /// Standard deviation of `a`, 1/s.
    pub fn sd(&self) -> f64 {
        self.var_a.max(0.0).sqrt()
    }

    /// Relative standard deviation of `a`.
    pub fn rel_sd(&self) -> f64 {
        self.sd() / self.a.abs()
    }
}
