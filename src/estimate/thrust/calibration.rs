//! Calibration flights of known mass, which make the track absolute, and
//! the honest sd of the absolute mass they give on another flight.
//!
//! A flight at mass `m` fixes the constant of `y = ln m - ln(n T_max)`
//! ([`super::track`]) at its blocks' mean point `P`: `c = ln m - y(P)`
//! (with the flight's learned slope, exponent and inflow `theta`). Later,
//! at a regime's level `L`,
//!
//! ```text
//! ln m_L = c + y(L) = ln m_cal + y(L) - y(P_cal)
//! ```
//!
//! # Between flights
//!
//! Within one flight `c` is known to the variance of a mean of its blocks
//! (`w`, a fraction of a per cent). Between flights it is not that good:
//! the battery's state, the air density, the motors' temperature, the
//! learned slope and exponent moving the level through `theta' (L - P)`.
//! Measured on the mismatch vehicle (docs/thrust.md, "Calibration"), the
//! scatter of `c` over independent unchanged flights is several times `w`.
//! So every calibration carries a between-flight variance `tau^2` of `c`,
//! and a flight's absolute mass has
//!
//! ```text
//! Var ln m_L = V(L) + w_bar / K + tau^2 (1 + 1 / K) + g' Cov(theta) g,     g = L - P_cal
//! ```
//!
//! (the calibration flights' mean of the constant misses the vehicle's by
//! `tau^2 / K + w_bar / K`, and this flight's constant is a draw of its own,
//! `tau^2`).
//!
//! From `K` calibration flights (one curve, `theta` fused by inverse
//! variance, each flight's `c_k = ln m_k - y(P_k)` under the fused `theta`):
//!
//! ```text
//! c_bar     = mean_k c_k,          P_bar = mean_k P_k,   m_ref = exp(c_bar + y(P_bar))
//! s^2       = sum_k (c_k - c_bar)^2 / (K - 1)                    (K >= 2)
//! tau^2     = ((K - 1) max(s^2 - w_bar, 0) + nu0 tau0^2) / (K - 1 + nu0)
//! ```
//!
//! with the prior `tau0` ([`BETWEEN_FLIGHT_PRIOR_SD`], measured) worth
//! `nu0` ([`PRIOR_DOF`]) flights' degrees of freedom: three flights give
//! two degrees of freedom, too few to state a variance alone (a chi-square
//! with 2 degrees of freedom is under a tenth of its mean one time in ten).
//! One flight gives `tau^2 = tau0^2`.

use super::curve_fit::{CurveParams, Point};
use crate::error::{EstimateError, Result};
use crate::estimate::fuse::{Gaussian, fuse};
use crate::thrust_curve::ThrustCurve;
use serde::{Deserialize, Serialize};

/// Smallest prior sd of the slope a calibration hands on (another day,
/// another battery, another air density).
pub const MIN_BETA_SD: f64 = 0.05;
/// Smallest prior sd of the voltage exponent a calibration hands on.
pub const MIN_EXPONENT_SD: f64 = 0.2;
/// The prior sd of the calibration constant `c` between flights, in `ln m`
/// (module docs): measured on the mismatch vehicle and the real flights
/// (docs/thrust.md, "Calibration").
pub const BETWEEN_FLIGHT_PRIOR_SD: f64 = 0.025;
/// Degrees of freedom the prior `tau0` is worth against the calibration
/// flights' own scatter.
pub const PRIOR_DOF: f64 = 4.0;

fn one() -> usize {
    1
}

fn prior_between_var() -> f64 {
    BETWEEN_FLIGHT_PRIOR_SD * BETWEEN_FLIGHT_PRIOR_SD
}

/// The thrust channel's calibration (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ThrustCalibration {
    /// The curve the command was read with.
    pub curve: ThrustCurve,
    /// The slope, voltage exponent and inflow learned, with their variances.
    pub params: CurveParams,
    /// The flights' mean point (`ln cbar`, `ln(V / V_ref)`, climb, `ln f_z`).
    pub point: Point,
    /// The within-flight variance of the constant's mean, `w_bar / K`
    /// (the variance of the mean of `y` over the flights' blocks).
    pub mean_var: f64,
    /// The mass at `point`, kg (the known mass for flights of one mass).
    pub mass_kg: f64,
    /// Blocks it was taken from.
    pub blocks: usize,
    /// Calibration flights it was taken from.
    #[serde(default = "one")]
    pub flights: usize,
    /// The between-flight variance of the constant, `tau^2` (module docs).
    #[serde(default = "prior_between_var")]
    pub between_var: f64,
}

impl ThrustCalibration {
    /// A calibration from one flight's parameters and mean point; its
    /// between-flight variance is the prior's.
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
            flights: 1,
            between_var: prior_between_var(),
        })
    }

    /// The constant `c = ln m - y(P)` under `params`.
    fn constant(&self, params: &CurveParams) -> f64 {
        self.mass_kg.ln() - params.y(&self.point)
    }

    /// The calibrations of several flights as one (module docs): those
    /// read with the first one's curve; None when there is none.
    pub fn combine(flights: &[ThrustCalibration]) -> Option<Self> {
        let first = flights.first()?;
        let same: Vec<&ThrustCalibration> =
            flights.iter().filter(|c| c.curve == first.curve).collect();
        let k = same.len() as f64;
        let param = |i: usize, mean: fn(&CurveParams) -> f64| {
            let g: Vec<Gaussian> = same
                .iter()
                .map(|c| Gaussian::new(mean(&c.params), c.params.var[i]))
                .collect();
            fuse(&g).unwrap_or(Gaussian::new(mean(&first.params), first.params.var[i]))
        };
        let (b, p, f) = (
            param(0, |c| c.beta),
            param(1, |c| c.exponent),
            param(2, |c| c.inflow),
        );
        let params = CurveParams {
            beta: b.mean,
            exponent: p.mean,
            inflow: f.mean,
            var: [b.var, p.var, f.var],
        };
        let mean = |get: fn(&Point) -> f64| same.iter().map(|c| get(&c.point)).sum::<f64>() / k;
        let point = Point {
            x1: mean(|p| p.x1),
            x2: mean(|p| p.x2),
            x3: mean(|p| p.x3),
            z: mean(|p| p.z),
        };
        let cs: Vec<f64> = same.iter().map(|c| c.constant(&params)).collect();
        let c_bar = cs.iter().sum::<f64>() / k;
        // each flight's within variance of its constant (exact for
        // calibrations of one flight, the ones a capture makes)
        let w_bar = same
            .iter()
            .map(|c| c.mean_var * c.flights as f64)
            .sum::<f64>()
            / k;
        let tau0 = prior_between_var();
        let between_var = if same.len() >= 2 {
            let s2 = cs.iter().map(|c| (c - c_bar).powi(2)).sum::<f64>() / (k - 1.0);
            ((k - 1.0) * (s2 - w_bar).max(0.0) + PRIOR_DOF * tau0) / (k - 1.0 + PRIOR_DOF)
        } else {
            tau0
        };
        let cal = Self {
            curve: first.curve,
            params,
            point,
            mean_var: w_bar / k,
            mass_kg: (c_bar + params.y(&point)).exp(),
            blocks: same.iter().map(|c| c.blocks).sum(),
            flights: same.len(),
            between_var,
        };
        cal.mass_kg.is_finite().then_some(cal)
    }

    /// The log mass of a level with mean point `level` and its own
    /// variance `level_var` under the flight's `params` (module docs).
    pub fn log_mass(&self, params: &CurveParams, level: &Point, level_var: f64) -> Gaussian {
        Gaussian::new(
            self.mass_kg.ln() + params.y(level) - params.y(&self.point),
            level_var
                + self.mean_var
                + self.between_var * (1.0 + 1.0 / self.flights.max(1) as f64)
                + params.var_of_difference(level, &self.point),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> CurveParams {
        CurveParams {
            beta: 0.9,
            exponent: 1.2,
            inflow: -0.02,
            var: [1e-3, 1e-2, 1e-4],
        }
    }

    fn point(z: f64) -> Point {
        Point {
            x1: -1.0,
            x2: -0.05,
            x3: 0.0,
            z,
        }
    }

    #[test]
    fn a_calibration_round_trips_and_refuses_a_bad_mass() {
        let (params, p) = (params(), point(2.28));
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

    /// GIVEN a calibration written before the between-flight terms WHEN
    /// read THEN it is one flight with the prior's between-flight variance.
    #[test]
    fn an_older_calibration_reads_as_one_flight_with_the_prior() {
        let c = ThrustCalibration::new(
            ThrustCurve::default(),
            &params(),
            &point(2.28),
            1e-5,
            0.455,
            300,
        )
        .unwrap();
        let mut v = serde_json::to_value(c).unwrap();
        let o = v.as_object_mut().unwrap();
        o.remove("flights");
        o.remove("between_var");
        let back: ThrustCalibration = serde_json::from_value(v).unwrap();
        assert_eq!(back, c);
        assert_eq!(back.between_var, BETWEEN_FLIGHT_PRIOR_SD.powi(2));
    }

    /// GIVEN three flights of one mass whose constants scatter by +-5 %
    /// (`ln f_z` moved, the command not) WHEN combined THEN the mass at
    /// the mean point is the known one, the between-flight variance is the
    /// pooled one of the module docs, and a level at a flight's point
    /// states that variance.
    #[test]
    fn three_flights_pool_their_scatter_with_the_prior() {
        let one = |z: f64| {
            ThrustCalibration::new(
                ThrustCurve::default(),
                &params(),
                &point(z),
                1e-6,
                0.455,
                100,
            )
            .unwrap()
        };
        let cal = ThrustCalibration::combine(&[one(2.23), one(2.28), one(2.33)]).unwrap();
        assert!((cal.mass_kg - 0.455).abs() < 1e-12, "{cal:?}");
        let s2: f64 = 0.05 * 0.05;
        let want =
            (2.0 * (s2 - 1e-6) + PRIOR_DOF * BETWEEN_FLIGHT_PRIOR_SD.powi(2)) / (2.0 + PRIOR_DOF);
        assert!((cal.between_var - want).abs() < 1e-12, "{cal:?}");
        assert!((cal.mean_var - 1e-6 / 3.0).abs() < 1e-15);
        assert_eq!((cal.flights, cal.blocks), (3, 300));
        // the first flight's point is 5 % heavier than the mean by this calibration
        let g = cal.log_mass(&params(), &point(2.23), 0.0);
        assert!((g.mean - (0.455f64.ln() + 0.05)).abs() < 1e-9, "{g:?}");
        assert!((g.var - (cal.mean_var + cal.between_var * 4.0 / 3.0)).abs() < 1e-12);
        assert!(ThrustCalibration::combine(&[]).is_none());
    }
}
