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
    /// The slope, voltage exponent and inflow learned, with their variances.
    pub params: CurveParams,
    /// The flight's mean point (`ln cbar`, `ln(V / V_ref)`, climb, `ln f_z`).
    pub point: Point,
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
            params: *params,
            point: *point,
            mean_var,
            mass_kg,
            blocks,
        })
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
            inflow: -0.02,
            var: [1e-3, 1e-2, 1e-4],
        };
        let p = Point {
            x1: -1.0,
            x2: -0.05,
            x3: 0.0,
            z: 2.28,
        };
        let c =
            ThrustCalibration::new(ThrustCurve::default(), &params, &p, 1e-5, 0.455, 300).unwrap();
        let back: ThrustCalibration =
            serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(back, c);
        assert_eq!(back.point, p);
        assert!(
            ThrustCalibration::new(ThrustCurve::default(), &params, &p, 1e-5, f64::NAN, 300)
                .is_err()
        );
        assert!(
            ThrustCalibration::new(ThrustCurve::default(), &params, &p, 1e-5, 0.455, 0).is_err()
        );
    }
}
