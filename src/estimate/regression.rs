//! The regression form of the discrete lateral model, in the
//! well-conditioned coordinates of [`crate::model`]:
//! `y(t) = psi1 y(t-1) + psi2 (y(t-1) - y(t-2)) + psi3 u(t)` with
//! `u(t) = p(t) + 2 p(t-1) + p(t-2)`.

use crate::error::{EstimateError, Result};

use crate::model::{LateralModel, RatioFit, psi_to_theta};
use crate::signal::solve::LinearFit;
use nalgebra::{Matrix3, Vector3};

/// First sample index every column starts at (the extended instruments
/// reach three samples back).
pub const T0: usize = 3;

/// Columns of the regression for `t` in `T0..N`.
#[derive(Debug, Clone, PartialEq)]
pub struct Columns {
    /// `y(t-1)`.
    pub level: Vec<f64>,
    /// `y(t-1) - y(t-2)`.
    pub slope: Vec<f64>,
    /// `u(t)`.
    pub input: Vec<f64>,
    /// `y(t-1) - 2 y(t-2) + y(t-3)` (an extra instrument).
    pub curvature: Vec<f64>,
    /// `u(t) - u(t-1)` (an extra instrument).
    pub input_change: Vec<f64>,
    /// `y(t)`, the regressand.
    pub target: Vec<f64>,
}

/// `u(t) = p(t) + 2 p(t-1) + p(t-2)` for `t >= 2` (zero before).
pub fn tustin_input(gyro: &[f64]) -> Vec<f64> {
    (0..gyro.len())
        .map(|t| {
            if t >= 2 {
                gyro[t] + 2.0 * gyro[t - 1] + gyro[t - 2]
            } else {
                0.0
            }
        })
        .collect()
}

impl Columns {
    /// Builds the columns from an output `y` and a gyro signal.
    pub fn new(gyro: &[f64], y: &[f64]) -> Result<Self> {
        let n = y.len();
        if gyro.len() != n {
            return Err(EstimateError::LengthMismatch(format!(
                "gyro {}, output {n}",
                gyro.len()
            )));
        }
        if n <= T0 + 10 {
            return Err(EstimateError::TooShort {
                needed: T0 + 11,
                got: n,
            });
        }
        let u = tustin_input(gyro);
        let r = T0..n;
        Ok(Self {
            level: r.clone().map(|t| y[t - 1]).collect(),
            slope: r.clone().map(|t| y[t - 1] - y[t - 2]).collect(),
            input: r.clone().map(|t| u[t]).collect(),
            curvature: r
                .clone()
                .map(|t| y[t - 1] - 2.0 * y[t - 2] + y[t - 3])
                .collect(),
            input_change: r.clone().map(|t| u[t] - u[t - 1]).collect(),
            target: r.map(|t| y[t]).collect(),
        })
    }

    /// The model's three regressors.
    pub fn regressors(&self) -> [&[f64]; 3] {
        [&self.level, &self.slope, &self.input]
    }

    /// Five instruments (three matching the regressors, two extra lags).
    pub fn instruments(&self) -> [&[f64]; 5] {
        [
            &self.level,
            &self.slope,
            &self.input,
            &self.curvature,
            &self.input_change,
        ]
    }

    /// Applies `f` to every column.
    pub fn map(&self, f: impl Fn(&[f64]) -> Vec<f64>) -> Self {
        Self {
            level: f(&self.level),
            slope: f(&self.slope),
            input: f(&self.input),
            curvature: f(&self.curvature),
            input_change: f(&self.input_change),
            target: f(&self.target),
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.target.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.target.is_empty()
    }
}

/// Turns a fit whose first three coefficients are `psi` into a ratio
/// estimate: eq. 10/11 on the marginal covariance of `psi`.
pub fn ratio_from_fit(
    model: &LateralModel,
    fit: &LinearFit,
) -> Result<(RatioFit, super::ratio::RatioEstimate)> {
    let psi = Vector3::new(fit.coef[0], fit.coef[1], fit.coef[2]);
    let cov_psi = Matrix3::from_fn(|i, j| fit.cov[(i, j)]);
    let ratio = model.fit_ratio(&psi, &cov_psi)?;
    finish(ratio, psi, cov_psi, fit)
}

fn finish(
    ratio: RatioFit,
    psi: Vector3<f64>,
    cov_psi: Matrix3<f64>,
    fit: &LinearFit,
) -> Result<(RatioFit, super::ratio::RatioEstimate)> {
    let m = psi_to_theta();
    let theta = m * psi;
    let est = super::ratio::RatioEstimate {
        a: ratio.a,
        var_a: ratio.var_a,
        theta: [theta[0], theta[1], theta[2]],
        cov_theta: m * cov_psi * m.transpose(),
        residual_var: fit.residual_var,
        misfit: ratio.misfit,
        samples: fit.n,
    };
    Ok((ratio, est))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_free_model_output_satisfies_the_regression_exactly() {
        let model = LateralModel::new(0.005);
        let a = 0.8;
        let th = model.theta(a);
        let gyro: Vec<f64> = (0..500).map(|k| (k as f64 * 0.02).sin()).collect();
        let u = tustin_input(&gyro);
        let mut y = vec![0.0; 500];
        for t in 2..500 {
            y[t] = -th[0] * y[t - 1] - th[1] * y[t - 2] + th[2] * u[t];
        }
        let c = Columns::new(&gyro, &y).unwrap();
        let psi = model.psi(a);
        for i in 0..c.len() {
            let pred = psi[0] * c.level[i] + psi[1] * c.slope[i] + psi[2] * c.input[i];
            assert!((pred - c.target[i]).abs() < 1e-12);
        }
    }
}
