//! How a motor command becomes thrust: the curve the autopilots assume,
//! as plain data, shared by the simulator (the true curve), the log and
//! MAVLink readers (the parameters a vehicle reports) and the thrust
//! estimator (the curve it starts from and corrects).
//!
//! A motor output `x` is a fraction of the output range, `0` at the
//! minimum PWM and `1` at the maximum (`x = (pwm - pwm_min) / (pwm_max -
//! pwm_min)`; PX4's `actuator_motors` are already such fractions). Of
//! that range the motor spins usefully from `spin_min` to `spin_max`
//! (ArduPilot's MOT_SPIN_MIN/MAX; PX4: 0 and 1), so the actuator is
//!
//! ```text
//! a    = clamp((x - spin_min) / (spin_max - spin_min), 0, 1)
//! c(a) = (1 - e) a + e a^2           e: MOT_THST_EXPO / THR_MDL_FAC
//! T_i  = T_max (V / V_ref)^p c(a_i)  V: battery terminal voltage
//! T    = sum_i T_i
//! ```
//!
//! ArduPilot's MOT_THST_EXPO and PX4's THR_MDL_FAC are the same `e`: the
//! share of thrust quadratic in the actuator. Thrust at a fixed command
//! grows with the voltage (rotor speed about linear in it, thrust about
//! quadratic in rotor speed, less the motor's losses): `p` near 1 to 2;
//! the estimator does not trust it, it learns the voltage's effect from
//! the flight. None of this is exact on a real vehicle; the curve is a
//! starting point, not a truth.

use serde::{Deserialize, Serialize};

/// The command-to-thrust curve (module docs), without the absolute
/// thrust scale, which is the vehicle's and the estimator's to learn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ThrustCurve {
    /// Quadratic share `e` of the curve, 0 to 1 (MOT_THST_EXPO, THR_MDL_FAC).
    pub expo: f64,
    /// Output fraction where useful thrust starts (MOT_SPIN_MIN), 0 to 1.
    pub spin_min: f64,
    /// Output fraction where it ends (MOT_SPIN_MAX), above `spin_min`, up to 1.
    pub spin_max: f64,
    /// Exponent `p` of thrust on the battery voltage at a fixed command.
    pub voltage_exponent: f64,
    /// The voltage `V_ref` the thrust scale is stated at, V.
    pub voltage_ref_v: f64,
}

impl ThrustCurve {
    /// ArduPilot's defaults (MOT_THST_EXPO 0.65, MOT_SPIN_MIN 0.15,
    /// MOT_SPIN_MAX 0.95) on a 4S battery stated at 16.8 V.
    pub const ARDUPILOT_DEFAULT: Self = Self {
        expo: 0.65,
        spin_min: 0.15,
        spin_max: 0.95,
        voltage_exponent: 1.0,
        voltage_ref_v: 16.8,
    };

    /// PX4's defaults (THR_MDL_FAC 0: linear, the full output range).
    pub const PX4_DEFAULT: Self = Self {
        expo: 0.0,
        spin_min: 0.0,
        spin_max: 1.0,
        voltage_exponent: 1.0,
        voltage_ref_v: 16.8,
    };

    /// The actuator `a` of output fraction `x`.
    pub fn actuator(&self, x: f64) -> f64 {
        let span = self.spin_max - self.spin_min;
        if span > 0.0 {
            ((x - self.spin_min) / span).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    /// Thrust fraction `c(a(x))` of output fraction `x`, 0 to 1.
    pub fn thrust_fraction(&self, x: f64) -> f64 {
        let a = self.actuator(x);
        (1.0 - self.expo) * a + self.expo * a * a
    }

    /// The output fraction that gives thrust fraction `c` (the inverse of
    /// [`Self::thrust_fraction`] on `[0, 1]`).
    pub fn output_for(&self, c: f64) -> f64 {
        let c = c.clamp(0.0, 1.0);
        let e = self.expo;
        let a = if e.abs() < 1e-9 {
            c
        } else {
            // e a^2 + (1 - e) a - c = 0, the root in [0, 1]
            let b = 1.0 - e;
            (-b + (b * b + 4.0 * e * c).sqrt()) / (2.0 * e)
        };
        self.spin_min + a * (self.spin_max - self.spin_min)
    }

    /// Thrust scale of voltage `v` against `V_ref`: `(v / V_ref)^p`; 1 for
    /// a voltage that is not positive and finite (no battery reading).
    pub fn voltage_factor(&self, v: f64) -> f64 {
        if v.is_finite() && v > 0.0 && self.voltage_ref_v > 0.0 {
            (v / self.voltage_ref_v).powf(self.voltage_exponent)
        } else {
            1.0
        }
    }

    /// Output fraction of a PWM between `pwm_min` and `pwm_max`, us; None
    /// for an empty range or a PWM that is not finite.
    pub fn fraction_of_pwm(pwm: f64, pwm_min: f64, pwm_max: f64) -> Option<f64> {
        (pwm.is_finite() && pwm_max > pwm_min).then(|| (pwm - pwm_min) / (pwm_max - pwm_min))
    }
}

impl Default for ThrustCurve {
    fn default() -> Self {
        Self::ARDUPILOT_DEFAULT
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_for_inverts_the_curve() {
        for curve in [ThrustCurve::ARDUPILOT_DEFAULT, ThrustCurve::PX4_DEFAULT] {
            for k in 0..=20 {
                let c = f64::from(k) / 20.0;
                let x = curve.output_for(c);
                assert!(
                    (curve.thrust_fraction(x) - c).abs() < 1e-12,
                    "{curve:?} {c}"
                );
            }
        }
    }

    #[test]
    fn the_curve_is_zero_below_spin_min_and_one_at_spin_max() {
        let c = ThrustCurve::ARDUPILOT_DEFAULT;
        assert_eq!(c.thrust_fraction(0.1), 0.0);
        assert!((c.thrust_fraction(0.95) - 1.0).abs() < 1e-12);
        assert!((c.thrust_fraction(1.0) - 1.0).abs() < 1e-12);
        // halfway along the actuator: (1 - e)/2 + e/4
        let x = 0.15 + 0.5 * 0.8;
        assert!((c.thrust_fraction(x) - (0.35 * 0.5 + 0.65 * 0.25)).abs() < 1e-12);
    }

    #[test]
    fn voltage_factor_and_pwm() {
        let c = ThrustCurve::ARDUPILOT_DEFAULT;
        assert!((c.voltage_factor(16.8) - 1.0).abs() < 1e-12);
        assert!((c.voltage_factor(15.12) - 0.9).abs() < 1e-12);
        assert_eq!(c.voltage_factor(f64::NAN), 1.0);
        assert_eq!(
            ThrustCurve::fraction_of_pwm(1500.0, 1000.0, 2000.0),
            Some(0.5)
        );
        assert_eq!(ThrustCurve::fraction_of_pwm(1500.0, 2000.0, 2000.0), None);
    }
}
