//! From the ratio `a = lambda / m` to a mass, with the drag law beyond the paper.
//!
//! The paper takes the drag coefficient `lambda` as the same at every mass.
//! Rotor drag (blade flapping, induced drag) grows with rotor speed, and in
//! hover rotor speed grows with the square root of thrust, so more
//! generally `lambda(m) = lambda_ref (m / m_ref)^gamma`: `gamma = 0` is the
//! paper's law, `gamma = 0.5` the momentum-theory one. Then
//!
//! ```text
//! a = lambda_ref (m / m_ref)^gamma / m   <=>   m = m_ref (a_ref / a)^(1 / (1 - gamma))
//! ```
//!
//! with `a_ref = lambda_ref / m_ref`. Variances follow by the Gauss
//! approximation in logarithms; with `gamma = 0` and no uncertainty on it
//! this is the paper's `P_m = (P_lambda a^2 + lambda^2 P_a) / a^4`.

use crate::error::{EstimateError, Result};
use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

/// A calibrated drag law for one axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DragLaw {
    /// Reference mass, kg.
    pub m_ref: f64,
    /// Drag coefficient at the reference mass, N s/m.
    pub lambda_ref: f64,
    /// Drag exponent gamma (dimensionless, 0 = the paper's law).
    pub gamma: f64,
    /// Covariance of `(ln lambda_ref, gamma)`.
    pub cov: [[f64; 2]; 2],
}

/// One flight of known mass used to calibrate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceFlight {
    /// Known mass, kg.
    pub mass: f64,
    /// Estimated ratio, 1/s.
    pub a: f64,
    /// Its variance, 1/s^2.
    pub var_a: f64,
}

/// A mass with its variance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MassEstimate {
    /// Mass, kg.
    pub mass: f64,
    /// Variance, kg^2.
    pub var: f64,
}

impl MassEstimate {
    /// Standard deviation, kg.
    pub fn sd(&self) -> f64 {
        self.var.max(0.0).sqrt()
    }
}

impl DragLaw {
    /// The law from one reference flight with a given (fixed) exponent.
    pub fn from_one(flight: ReferenceFlight, gamma: f64) -> Result<Self> {
        check_flight(&flight)?;
        check_gamma(gamma)?;
        Ok(Self {
            m_ref: flight.mass,
            lambda_ref: flight.a * flight.mass,
            gamma,
            cov: [[flight.var_a / (flight.a * flight.a), 0.0], [0.0, 0.0]],
        })
    }

    /// Fits `lambda_ref` and `gamma` from two or more flights of different
    /// mass: weighted least squares of `ln(a m) = ln lambda_ref + gamma
    /// ln(m / m_ref)`, with `m_ref` the first flight's mass.
    pub fn fit(flights: &[ReferenceFlight]) -> Result<Self> {
        let first = *flights
            .first()
            .ok_or(EstimateError::TooShort { needed: 1, got: 0 })?;
        if flights.len() == 1 {
            return Self::from_one(first, 0.0);
        }
        let m_ref = first.mass;
        let mut info = Matrix2::zeros();
        let mut rhs = Vector2::zeros();
        for f in flights {
            check_flight(f)?;
            let w = f.a * f.a / f.var_a; // 1 / var(ln a)
            let x = Vector2::new(1.0, (f.mass / m_ref).ln());
            info += w * x * x.transpose();
            rhs += w * x * (f.a * f.mass).ln();
        }
        let cov = info
            .try_inverse()
            .filter(|c| c.iter().all(|v| v.is_finite()))
            .ok_or_else(|| {
                EstimateError::InvalidArgument(
                    "drag exponent needs flights of different mass".into(),
                )
            })?;
        let p = cov * rhs;
        check_gamma(p[1])?;
        Ok(Self {
            m_ref,
            lambda_ref: p[0].exp(),
            gamma: p[1],
            cov: [[cov[(0, 0)], cov[(0, 1)]], [cov[(1, 0)], cov[(1, 1)]]],
        })
    }

    /// `lambda_ref` from one or more flights with the exponent fixed to
    /// `gamma`: the weighted mean of `ln(a m) - gamma ln(m / m_ref)`.
    pub fn fit_with_gamma(flights: &[ReferenceFlight], gamma: f64) -> Result<Self> {
        check_gamma(gamma)?;
        let first = *flights
            .first()
            .ok_or(EstimateError::TooShort { needed: 1, got: 0 })?;
        let (mut w_sum, mut wy) = (0.0, 0.0);
        for f in flights {
            check_flight(f)?;
            let w = f.a * f.a / f.var_a;
            w_sum += w;
            wy += w * ((f.a * f.mass).ln() - gamma * (f.mass / first.mass).ln());
        }
        Ok(Self {
            m_ref: first.mass,
            lambda_ref: (wy / w_sum).exp(),
            gamma,
            cov: [[1.0 / w_sum, 0.0], [0.0, 0.0]],
        })
    }

    /// The same law with the exponent fixed to `gamma` (its variance dropped).
    pub fn with_gamma(mut self, gamma: f64) -> Result<Self> {
        check_gamma(gamma)?;
        self.gamma = gamma;
        self.cov[0][1] = 0.0;
        self.cov[1][0] = 0.0;
        self.cov[1][1] = 0.0;
        Ok(self)
    }

    /// The ratio this law predicts at mass `m`.
    pub fn ratio_at(&self, m: f64) -> f64 {
        self.lambda_ref * (m / self.m_ref).powf(self.gamma) / m
    }

    /// The mass for a measured ratio `a` with variance `var_a`.
    pub fn mass(&self, a: f64, var_a: f64) -> Result<MassEstimate> {
        if !(a.is_finite() && a > 0.0 && var_a.is_finite() && var_a >= 0.0) {
            return Err(EstimateError::InvalidArgument(format!(
                "ratio {a} with variance {var_a}"
            )));
        }
        let k = 1.0 / (1.0 - self.gamma);
        let a_ref = self.lambda_ref / self.m_ref;
        let log_ratio = (a_ref / a).ln();
        let mass = self.m_ref * (log_ratio * k).exp();
        // d ln m / d (ln lambda_ref, gamma), and d ln m / d ln a.
        let g = Vector2::new(k, log_ratio * k * k);
        let c = Matrix2::new(
            self.cov[0][0],
            self.cov[0][1],
            self.cov[1][0],
            self.cov[1][1],
        );
        let var_log = (g.transpose() * c * g)[0] + k * k * var_a / (a * a);
        Ok(MassEstimate {
            mass,
            var: mass * mass * var_log,
        })
    }

    /// Standard deviation of gamma.
    pub fn gamma_sd(&self) -> f64 {
        self.cov[1][1].max(0.0).sqrt()
    }
}

fn check_flight(f: &ReferenceFlight) -> Result<()> {
    let ok = f.mass.is_finite() && f.mass > 0.0 && f.a.is_finite() && f.a > 0.0;
    if ok && f.var_a.is_finite() && f.var_a > 0.0 {
        Ok(())
    } else {
        Err(EstimateError::InvalidArgument(format!(
            "reference flight mass {} kg, ratio {} with variance {}",
            f.mass, f.a, f.var_a
        )))
    }
}

/// The drag exponents a law may have, as a range in words: below -1 the
/// law is not a drag, at 1 the mass no longer follows from the ratio.
pub const GAMMA_RANGE: &str = "[-1, 0.95)";
/// The lowest drag exponent (included).
pub const GAMMA_MIN: f64 = -1.0;
/// The drag exponent's upper end (excluded).
pub const GAMMA_END: f64 = 0.95;

/// Checks a drag exponent against [`GAMMA_RANGE`] (the one check: the
/// configuration, `simulate` and the fits all call it).
pub fn check_gamma(gamma: f64) -> Result<()> {
    if gamma.is_finite() && (GAMMA_MIN..GAMMA_END).contains(&gamma) {
        Ok(())
    } else {
        Err(EstimateError::InvalidArgument(format!(
            "drag exponent {gamma} outside {GAMMA_RANGE}"
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn flight(mass: f64, gamma: f64, rel_sd: f64) -> ReferenceFlight {
        let a = 0.36 * (mass / 0.455f64).powf(gamma) / mass;
        ReferenceFlight {
            mass,
            a,
            var_a: (rel_sd * a).powi(2),
        }
    }

    #[test]
    fn paper_law_gives_lambda_over_a_and_gauss_variance() {
        let law = DragLaw::from_one(flight(0.455, 0.0, 0.01), 0.0).unwrap();
        assert_relative_eq!(law.lambda_ref, 0.36, max_relative = 1e-12);
        let a: f64 = 0.36 / 0.582;
        let var_a = (0.01 * a).powi(2);
        let m = law.mass(a, var_a).unwrap();
        assert_relative_eq!(m.mass, 0.582, max_relative = 1e-12);
        // P_m = (P_lambda a^2 + lambda^2 P_a) / a^4
        let p_lambda = (0.01 * 0.36f64).powi(2);
        let expect = (p_lambda * a * a + 0.36 * 0.36 * var_a) / a.powi(4);
        assert_relative_eq!(m.var, expect, max_relative = 1e-9);
    }

    #[test]
    fn fitted_exponent_recovers_gamma_and_mass() {
        let law = DragLaw::fit(&[flight(0.455, 0.5, 0.01), flight(0.582, 0.5, 0.01)]).unwrap();
        assert_relative_eq!(law.gamma, 0.5, epsilon = 1e-9);
        assert_relative_eq!(
            law.ratio_at(0.510),
            flight(0.510, 0.5, 0.0).a,
            max_relative = 1e-9
        );
        let m = law.mass(flight(0.510, 0.5, 0.0).a, 1e-8).unwrap();
        assert_relative_eq!(m.mass, 0.510, max_relative = 1e-9);
        assert!(law.gamma_sd() > 0.0 && m.sd() > 0.0);
    }

    #[test]
    fn paper_law_on_gamma_half_flights_is_biased() {
        let law = DragLaw::from_one(flight(0.455, 0.5, 0.01), 0.0).unwrap();
        let m = law.mass(flight(0.510, 0.5, 0.0).a, 1e-8).unwrap();
        assert!((m.mass - 0.510).abs() > 0.02, "{}", m.mass);
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(DragLaw::fit(&[]).is_err());
        assert!(DragLaw::fit(&[flight(0.455, 0.0, 0.01), flight(0.455, 0.0, 0.01)]).is_err());
        let law = DragLaw::from_one(flight(0.455, 0.0, 0.01), 0.0).unwrap();
        assert!(law.mass(f64::NAN, 1.0).is_err());
        assert!(law.mass(-1.0, 1.0).is_err());
        assert!(law.with_gamma(1.0).is_err());
    }
}
