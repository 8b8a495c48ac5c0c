//! The thrust channel's settings, with their units, defaults and ranges,
//! checked once in [`ThrustConfig::validate`].

use crate::error::{EstimateError, Result};
use crate::thrust_curve::ThrustCurve;
use serde::{Deserialize, Serialize};

/// Settings of the thrust channel (module docs of [`super`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ThrustConfig {
    /// The curve the vehicle states (or the calibration's), the starting
    /// point the estimator corrects.
    pub curve: ThrustCurve,
    /// Block length, s, 0.1 to 5.
    pub block_s: f64,
    /// Samples left out after a segment start (ground effect, take-off), s, 0 to 60.
    pub holdoff_s: f64,
    /// Roll or pitch rate above which a sample is an aggressive manoeuvre, rad/s, > 0.
    pub max_body_rate: f64,
    /// `|f_z - g|` above which a sample is an aggressive manoeuvre, m/s^2, > 0.
    pub max_accel_dev: f64,
    /// A motor whose actuator (after the spin range) is within this of 0
    /// or 1 is saturated, 0 to 0.2.
    pub saturation_margin: f64,
    /// A block counts with at least this share of its samples accepted, 0 to 1.
    pub min_block_share: f64,
    /// Candidate change times: within this many blocks of the end, >= `min_after`.
    pub window_blocks: usize,
    /// Blocks after a candidate change time before it is tested, >= 1.
    pub min_after: usize,
    /// Reference blocks before a candidate, at least, >= 2.
    pub min_before: usize,
    /// Reference blocks before a candidate, at most, >= `min_before`.
    pub ref_blocks: usize,
    /// The smallest step of `ln m` the change test on `y` decides, 0 to 0.2
    /// (the model's own error on climbs and manoeuvres: a few % in
    /// simulation; on the real flights, with the phase gate's climb and
    /// share limits, 0.07 decides 2 false changes and 0.08 none; a +55 g
    /// payload on the 0.455 kg vehicle is 0.114, +10 % is 0.095).
    pub min_change: f64,
    /// `min_change` on a flight that has logged no battery voltage, 0 to
    /// 0.5: the pack's sag under load is then not modelled, and a pack's
    /// sag at twice the hover current moves thrust per command by 10 to
    /// 20 % (docs/thrust.md, erle 103).
    #[serde(default = "default_min_change_without_voltage")]
    pub min_change_without_voltage: f64,
    /// The smallest step of a motor's log share about the mean the
    /// imbalance test decides, 0 to 1 (on the real flights the shares move
    /// by 0.1 to 0.4 in manoeuvres; a motor losing 40 % of its thrust
    /// moves its own by 0.38 on a quad, 0.45 on an octo).
    pub min_imbalance_change: f64,
    /// False alarms per flight hour of each change test, > 0.
    pub false_alarms_per_hour: f64,
    /// Floor of the blocks' residual sd of `y`, > 0.
    pub sd_floor: f64,
    /// Prior sd of the curve's slope `beta` about 1, > 0.
    pub beta_prior_sd: f64,
    /// Prior sd of the voltage exponent about the curve's, > 0.
    pub exponent_prior_sd: f64,
    /// The flight-phase gate on blocks ([`super::phase`]), each limit > 0.
    pub phase: PhaseLimits,
}

impl Default for ThrustConfig {
    fn default() -> Self {
        Self {
            curve: ThrustCurve::ARDUPILOT_DEFAULT,
            block_s: 0.5,
            holdoff_s: 3.0,
            max_body_rate: 1.5,
            max_accel_dev: 4.0,
            saturation_margin: 0.02,
            min_block_share: 0.5,
            window_blocks: 8,
            min_after: 2,
            min_before: 10,
            ref_blocks: 40,
            min_change: 0.08,
            min_change_without_voltage: default_min_change_without_voltage(),
            min_imbalance_change: 0.15,
            false_alarms_per_hour: 0.01,
            sd_floor: 0.004,
            beta_prior_sd: 0.1,
            exponent_prior_sd: 0.5,
            phase: PhaseLimits::default(),
        }
    }
}

impl ThrustConfig {
    /// The settings with the curve `curve`.
    pub fn with_curve(curve: ThrustCurve) -> Self {
        Self {
            curve,
            ..Self::default()
        }
    }

    /// Refuses a setting outside its range, naming it.
    pub fn validate(&self) -> Result<()> {
        let ph = &self.phase;
        let checks: [(&str, bool); 16] = [
            ("min_change", (0.0..=0.2).contains(&self.min_change)),
            (
                "min_change_without_voltage",
                (0.0..=0.5).contains(&self.min_change_without_voltage),
            ),
            (
                "min_imbalance_change",
                (0.0..=1.0).contains(&self.min_imbalance_change),
            ),
            ("block_s", (0.1..=5.0).contains(&self.block_s)),
            ("holdoff_s", (0.0..=60.0).contains(&self.holdoff_s)),
            ("max_body_rate", self.max_body_rate > 0.0),
            ("max_accel_dev", self.max_accel_dev > 0.0),
            (
                "saturation_margin",
                (0.0..=0.2).contains(&self.saturation_margin),
            ),
            (
                "min_block_share",
                (0.0..=1.0).contains(&self.min_block_share),
            ),
            (
                "window_blocks",
                self.min_after >= 1 && self.window_blocks >= self.min_after,
            ),
            (
                "ref_blocks",
                self.min_before >= 2 && self.ref_blocks >= self.min_before,
            ),
            ("false_alarms_per_hour", self.false_alarms_per_hour > 0.0),
            ("sd_floor", self.sd_floor > 0.0),
            ("beta_prior_sd", self.beta_prior_sd > 0.0),
            ("exponent_prior_sd", self.exponent_prior_sd > 0.0),
            (
                "phase",
                [
                    ph.max_block_accel,
                    ph.max_command_drop,
                    ph.max_command_rise,
                    ph.settle_band,
                    ph.max_command_step,
                    ph.max_descent,
                    ph.max_climb,
                    ph.min_free_share,
                    ph.max_lateral_accel,
                ]
                .iter()
                .all(|v| *v > 0.0),
            ),
        ];
        let curve_ok = self.curve.spin_max > self.curve.spin_min
            && (0.0..=1.0).contains(&self.curve.expo)
            && self.curve.voltage_ref_v > 0.0
            && self.curve.voltage_exponent.is_finite();
        match checks.iter().find(|(_, ok)| !ok) {
            Some((name, _)) => Err(EstimateError::InvalidArgument(format!(
                "thrust channel setting {name} out of range"
            ))),
            None if !curve_ok => Err(EstimateError::InvalidArgument(
                "thrust curve out of range".into(),
            )),
            None => Ok(()),
        }
    }
}

/// The phase gate's limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PhaseLimits {
    /// Largest `|f_z - g|` of a block mean, m/s^2.
    pub max_block_accel: f64,
    /// Largest fall of `ln cbar` below its mean.
    pub max_command_drop: f64,
    /// Largest rise of `ln cbar` above its mean.
    pub max_command_rise: f64,
    /// Band of `ln cbar` about its mean that counts as steady.
    pub settle_band: f64,
    /// Largest step of `ln cbar` from the block before (a manoeuvre under way).
    pub max_command_step: f64,
    /// Fastest measured descent of a block, m/s (beyond: the vortex-ring range).
    pub max_descent: f64,
    /// Fastest measured climb of a block, m/s (beyond: an inflow loss
    /// the linear `k w` does not follow; the real flights' blocks reach
    /// 1 to 2 m/s in ordinary climbs, erle 181's punch-outs 2 to 6 m/s).
    #[serde(default = "default_max_climb")]
    pub max_climb: f64,
    /// Smallest share of a block's samples the sample gate accepted for
    /// the block to be free flight (below: a manoeuvre in part).
    #[serde(default = "default_min_free_share")]
    pub min_free_share: f64,
    /// Largest lateral specific force of a block mean, m/s^2 (beyond:
    /// fast flight or a strong wind, an inflow not modelled).
    pub max_lateral_accel: f64,
    /// Blocks left out after any block this gate left out (the
    /// manoeuvre's wake: the inflow and the controller settling).
    pub recover_blocks: usize,
}

impl Default for PhaseLimits {
    fn default() -> Self {
        Self {
            max_block_accel: 2.5,
            max_command_drop: 0.15,
            max_command_rise: 0.45,
            settle_band: 0.06,
            max_command_step: 0.3,
            max_descent: 2.0,
            max_climb: default_max_climb(),
            min_free_share: default_min_free_share(),
            max_lateral_accel: 2.5,
            recover_blocks: 3,
        }
    }
}

/// The default of [`ThrustConfig::min_change_without_voltage`] (also for
/// settings written before it existed).
fn default_min_change_without_voltage() -> f64 {
    0.2
}

/// The default of [`PhaseLimits::min_free_share`] (also for settings
/// written before it existed).
fn default_min_free_share() -> f64 {
    0.8
}

/// The default of [`PhaseLimits::max_climb`] (also for settings written
/// before it existed).
fn default_max_climb() -> f64 {
    2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_are_valid_and_a_bad_setting_is_named() {
        assert!(ThrustConfig::default().validate().is_ok());
        let bad = ThrustConfig {
            min_after: 9,
            ..ThrustConfig::default()
        };
        let e = bad.validate().unwrap_err().to_string();
        assert!(e.contains("window_blocks"), "{e}");
        let nan = ThrustConfig {
            block_s: f64::NAN,
            ..ThrustConfig::default()
        };
        assert!(nan.validate().is_err());
    }
}
