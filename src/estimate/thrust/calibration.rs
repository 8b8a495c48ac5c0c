//! A calibration flight of known mass, which makes the track absolute.
//!
//! A flight at mass `m_cal` fixes the constant of `y = ln m - ln(n T_max)`
//! at its blocks' mean point `R_cal` ([`super::track`]): later,
//! `ln m_b = ln m_cal + y(P_b) - y(R_cal)`. What is saved beside lambda and
//! gamma: the curve assumed, the slope and voltage exponent learned (with
//! their covariance; they become the next flights' priors), the mean point
//! and the variance of its mean, and the mass.

use super::curve_fit::{CurveParams, Point};
use crate::error::{EstimateError, Result};
use crate::thrust_curve::ThrustCurve;
use serde::{Deserialize, Serialize};

/// Smallest prior sd of the slope a calibration hands on (another day,
/// another battery, another air density).
pub const MIN_BETA_SD: f64 = 0.05;
/// Smallest prior sd of the voltage exponent a calibration hands on.
pub const MIN_EXPONENT_SD: f64 = 0.2;

/// The thrust channel's calibration (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ThrustCalibration {
    /// The curve the command was read with.
    pub curve: ThrustCurve,
    /// The curve's local slope learned.
    pub beta: f64,
    /// The voltage exponent learned.
    pub voltage_exponent: f64,
    /// Covariance of `(beta, voltage_exponent)`, row-major.
    pub cov: [[f64; 2]; 2],
    /// Mean `ln cbar` of the flight's blocks.
    pub ln_share: f64,
    /// Mean `ln(V / V_ref)`.
    pub ln_voltage: f64,
    /// Mean `ln f_z`.
    pub ln_specific_force: f64,
    /// Variance of the mean of `y` over the flight's blocks.
    pub mean_var: f64,
    /// The flight's known mass, kg.
    pub mass_kg: f64,
    /// Blocks it was taken from.
    pub blocks: usize,
}

impl ThrustCalibration {
    /// A calibration from a flight's parameters and mean point.
    pub fn new(
        curve: ThrustCurve,
        params: &CurveParams,
        point: &Point,
        mean_var: f64,
        mass_kg: f64,
        blocks: usize,
    ) -> Result<Self> {
        let finite = [
            params.beta,
            params.exponent,
            point.x1,
            point.x2,
            point.z,
            mean_var,
        ]
        .iter()
        .all(|v| v.is_finite());
        if !(mass_kg.is_finite() && mass_kg > 0.0 && finite) || blocks == 0 {
            return Err(EstimateError::InvalidArgument(format!(
                "thrust calibration: mass {mass_kg} kg, {blocks} blocks"
            )));
        }
        Ok(Self {
            curve,
            beta: params.beta,
            voltage_exponent: params.exponent,
            cov: params.cov,
            ln_share: point.x1,
            ln_voltage: point.x2,
            ln_specific_force: point.z,
            mean_var,
            mass_kg,
            blocks,
        })
    }

    /// The mean point.
    pub fn point(&self) -> Point {
        Point {
            x1: self.ln_share,
            x2: self.ln_voltage,
            z: self.ln_specific_force,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_calibration_round_trips_and_refuses_a_bad_mass() {
        let params = CurveParams {
            beta: 0.9,
            exponent: 1.2,
            cov: [[1e-3, 0.0], [0.0, 1e-2]],
        };
        let p = Point {
            x1: -1.0,
            x2: -0.05,
            z: 2.28,
        };
        let c =
            ThrustCalibration::new(ThrustCurve::default(), &params, &p, 1e-5, 0.455, 300).unwrap();
        let back: ThrustCalibration =
            serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(back, c);
        assert_eq!(back.point(), p);
        assert!(
            ThrustCalibration::new(ThrustCurve::default(), &params, &p, 1e-5, f64::NAN, 300)
                .is_err()
        );
        assert!(
            ThrustCalibration::new(ThrustCurve::default(), &params, &p, 1e-5, 0.455, 0).is_err()
        );
    }
}
