//! The one typed configuration: defaults embedded in the binary
//! (`config/massest.toml`), then a file, then `MASSEST__SECTION__KEY`
//! environment variables. Unknown keys, out-of-range values and values
//! that break a rule between keys are errors that name the key; the ranges
//! and rules are declared once, in [`keys`], and checked there, so that a
//! configuration that loads is one every command runs on.

pub mod keys;

use serde::{Deserialize, Serialize};
use std::path::Path;
use thiserror::Error;

/// The embedded defaults.
pub const DEFAULTS_TOML: &str = include_str!("../config/massest.toml");

/// A configuration that could not be loaded or is out of range.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The sources did not parse or held unknown keys.
    #[error("configuration: {0}")]
    Load(String),
    /// A value is outside its range.
    #[error("configuration key {key}: {value} is outside {range}")]
    Range {
        /// Dotted key name.
        key: &'static str,
        /// The value given.
        value: String,
        /// The valid range.
        range: String,
    },
    /// A value breaks a rule tying it to other keys ([`keys::rules`]).
    #[error("configuration key {key}: {value} must be >= {relation} ({limit}): {why}")]
    Rule {
        /// Dotted key name.
        key: &'static str,
        /// The value given.
        value: String,
        /// The limit in words.
        relation: String,
        /// The limit's value, with its unit.
        limit: String,
        /// Why the rule holds.
        why: String,
    },
}

/// Which IMU message feeds the estimator. The MAVLink names apply to
/// tlogs and links; the onboard-log names to ULog and DataFlash logs. With
/// "auto", each format takes its usual one (docs/flight-logs.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImuSource {
    /// The first that streams (MAVLink); sensor_combined, else vehicle_imu,
    /// else sensor_gyro with sensor_accel (ULog); IMU (DataFlash).
    Auto,
    /// RAW_IMU.
    RawImu,
    /// SCALED_IMU.
    ScaledImu,
    /// SCALED_IMU2.
    ScaledImu2,
    /// SCALED_IMU3.
    ScaledImu3,
    /// HIGHRES_IMU.
    HighresImu,
    /// ULog sensor_combined.
    SensorCombined,
    /// ULog vehicle_imu (instance `input.imu_instance`).
    VehicleImu,
    /// ULog sensor_gyro with the latest sensor_accel (instance `input.imu_instance`).
    SensorGyro,
    /// DataFlash IMU (instance `input.imu_instance`).
    Imu,
}

impl ImuSource {
    /// The MAVLink message this names; None for "auto" and for the names
    /// of onboard-log topics, which on a MAVLink link mean "auto" (and a
    /// MAVLink name means "auto" when reading an onboard log).
    pub fn mavlink(self) -> Option<Self> {
        match self {
            Self::RawImu
            | Self::ScaledImu
            | Self::ScaledImu2
            | Self::ScaledImu3
            | Self::HighresImu => Some(self),
            Self::Auto | Self::SensorCombined | Self::VehicleImu | Self::SensorGyro | Self::Imu => {
                None
            }
        }
    }
}

/// Which message carries the pilot's reference. Each name belongs to one
/// format, and each of a family reads its equivalent in the other formats
/// ([`ReferenceSource::family`]), so one setting serves tlogs, ULog and
/// DataFlash logs alike.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceSource {
    /// RC_CHANNELS sticks.
    RcChannels,
    /// MANUAL_CONTROL x (pitch) and y (roll).
    ManualControl,
    /// ATTITUDE_TARGET attitude.
    AttitudeTarget,
    /// NAV_CONTROLLER_OUTPUT nav_roll, nav_pitch.
    NavControllerOutput,
    /// ULog manual_control_setpoint sticks.
    ManualControlSetpoint,
    /// ULog vehicle_attitude_setpoint q_d.
    VehicleAttitudeSetpoint,
    /// ULog vehicle_rates_setpoint roll and pitch rates.
    VehicleRatesSetpoint,
    /// DataFlash RCIN channels.
    Rcin,
    /// DataFlash ATT DesRoll, DesPitch.
    Att,
    /// By flight mode ([`crate::flight_mode`]): the RC PWM (RC_CHANNELS,
    /// input_rc, RCIN) where the sticks command the attitude, the
    /// navigation targets where the position controller flies; a change
    /// between the two splits the segment. Without a logged mode (a
    /// simulated log): the RC PWM.
    Auto,
    /// MAVLink POSITION_TARGET_LOCAL_NED: the target acceleration (else
    /// velocity, else position) as the tilt it asks for.
    PositionTargetLocalNed,
    /// ULog trajectory_setpoint (else vehicle_local_position_setpoint):
    /// the target acceleration (else velocity) as the tilt it asks for.
    TrajectorySetpoint,
    /// DataFlash NTUN (ArduCopter 3.x): the target velocity DVelX, DVelY,
    /// differenced, as the tilt its acceleration asks for. Reads PSCN/PSCE
    /// too (one family).
    Ntun,
    /// DataFlash PSCN, PSCE (ArduCopter 4.x): the target velocity TVN,
    /// TVE, differenced, as the tilt its acceleration asks for. Reads NTUN
    /// too (one family).
    Pscn,
}

/// What a reference source measures, whatever the format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReferenceFamily {
    /// RC PWM of the roll and pitch channels: RC_CHANNELS, input_rc, RCIN.
    RcPwm,
    /// Normalised sticks: MANUAL_CONTROL, manual_control_setpoint.
    Sticks,
    /// The attitude set point: ATTITUDE_TARGET, vehicle_attitude_setpoint, ATT.
    Attitude,
    /// The rate set point: vehicle_rates_setpoint (no MAVLink or DataFlash equivalent read).
    Rates,
    /// The navigation controller's roll and pitch: NAV_CONTROLLER_OUTPUT.
    Navigation,
    /// The navigation targets as a tilt ([`crate::nav_reference`]):
    /// POSITION_TARGET_LOCAL_NED, trajectory_setpoint, NTUN or PSCN/PSCE.
    NavTarget,
}

impl ReferenceSource {
    /// The family: the one table of which message each format reads
    /// (`auto`: the RC PWM, with the navigation targets besides, chosen by
    /// mode: [`Self::by_mode`]).
    pub fn family(self) -> ReferenceFamily {
        match self {
            Self::RcChannels | Self::Rcin | Self::Auto => ReferenceFamily::RcPwm,
            Self::ManualControl | Self::ManualControlSetpoint => ReferenceFamily::Sticks,
            Self::AttitudeTarget | Self::VehicleAttitudeSetpoint | Self::Att => {
                ReferenceFamily::Attitude
            }
            Self::VehicleRatesSetpoint => ReferenceFamily::Rates,
            Self::NavControllerOutput => ReferenceFamily::Navigation,
            Self::PositionTargetLocalNed | Self::TrajectorySetpoint | Self::Ntun | Self::Pscn => {
                ReferenceFamily::NavTarget
            }
        }
    }

    /// The reference is chosen by flight mode (`auto`).
    pub fn by_mode(self) -> bool {
        self == Self::Auto
    }

    /// Whether the decoders read `family` at all: the configured family,
    /// and under `auto` both the RC PWM and the navigation targets.
    pub fn reads(self, family: ReferenceFamily) -> bool {
        self.family() == family || (self.by_mode() && family == ReferenceFamily::NavTarget)
    }
}

/// `[link]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkConfig {
    /// The vehicle's link address.
    pub connect: String,
    /// Extra output links.
    pub outputs: Vec<String>,
}

/// `[daemon]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DaemonConfig {
    /// Our component id.
    pub component_id: u8,
    /// s.
    pub no_imu_s: f64,
    /// s.
    pub link_timeout_s: f64,
    /// Hz.
    pub imu_stream_hz: f64,
    /// Hz.
    pub rc_stream_hz: f64,
    /// Samples.
    pub queue_capacity: u64,
    /// s.
    pub log_interval_s: f64,
    /// ms.
    pub udp_drain_ms: u64,
}

/// `[signing]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SigningConfig {
    /// Key file; empty = none.
    pub key_file: String,
    /// Drop unsigned frames.
    pub require_signed: bool,
    /// Our link id.
    pub link_id: u8,
}

/// `[vehicle]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleConfig {
    /// MAVLink system id, 0 = learn.
    pub system_id: u8,
    /// kg.
    pub reference_mass_kg: f64,
}

/// `[input]`: which messages feed the estimator.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputConfig {
    /// IMU message.
    pub imu_source: ImuSource,
    /// IMU instance of an onboard log.
    pub imu_instance: u8,
    /// Reference message.
    pub reference_source: ReferenceSource,
    /// Roll stick channel.
    pub rc_roll_channel: u8,
    /// Pitch stick channel.
    pub rc_pitch_channel: u8,
    /// PWM low end, us.
    pub rc_min_us: u16,
    /// PWM high end, us.
    pub rc_max_us: u16,
    /// Hz.
    pub min_rate_hz: f64,
    /// Hz.
    pub max_rate_hz: f64,
    /// Sample periods.
    pub gap_periods: f64,
    /// s.
    pub restart_s: f64,
    /// Samples.
    pub bias_min_samples: u64,
    /// Intervals.
    pub rate_window: u64,
}

/// `[calibration]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationConfig {
    /// Calibration file; empty = none.
    pub path: String,
    /// Relative sd.
    pub max_rel_sd: f64,
}

/// What LAND NOW also does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LandAction {
    /// Only the alert.
    None,
    /// Also COMMAND_LONG NAV_LAND.
    Land,
}

/// `[alerts]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AlertsConfig {
    /// kg.
    pub max_mass_kg: f64,
    /// kg.
    pub payload_step_kg: f64,
    /// 0..1.
    pub confidence: f64,
    /// 1/h.
    pub false_alarms_per_hour: f64,
    /// none / land.
    pub land_action: LandAction,
    /// Solves.
    pub land_hold_solves: u32,
    /// s.
    pub land_repeat_s: f64,
    /// Relative sd.
    pub land_max_rel_sd: f64,
}

/// `[estimator]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorConfig {
    /// s.
    pub window_s: f64,
    /// s.
    pub solve_every_s: f64,
    /// dimensionless.
    pub drag_exponent: f64,
    /// 1/s^2 per sample.
    pub ekf_q_a: f64,
    /// s.
    pub min_segment_s: f64,
    /// s.
    pub max_segment_s: f64,
    /// s.
    pub hac_s: f64,
    /// refits: how many times a segment's instrument model is refitted,
    /// at `min_segment_s` x 1, 2, 4, ... of segment age.
    pub instrument_refits: u32,
    /// The thrust channel beside the drag channel where the vehicle
    /// streams motor outputs (off by default: docs/thrust.md).
    pub thrust_channel: bool,
}

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// `[link]`.
    pub link: LinkConfig,
    /// `[daemon]`.
    pub daemon: DaemonConfig,
    /// `[signing]`.
    pub signing: SigningConfig,
    /// `[vehicle]`.
    pub vehicle: VehicleConfig,
    /// `[input]`.
    pub input: InputConfig,
    /// `[calibration]`.
    pub calibration: CalibrationConfig,
    /// `[alerts]`.
    pub alerts: AlertsConfig,
    /// `[estimator]`.
    pub estimator: EstimatorConfig,
}

impl Config {
    /// The embedded defaults alone: the one source of every default (the
    /// library's settings are built from a `Config`, never from numbers of
    /// their own).
    pub fn embedded() -> Self {
        Self::from_toml_str(DEFAULTS_TOML).expect("the embedded defaults parse (tested)")
    }

    /// A whole configuration from TOML text alone (no embedded defaults
    /// under it, no environment): every key must be there; validated.
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        let cfg: Self = config::Config::builder()
            .add_source(config::File::from_str(text, config::FileFormat::Toml))
            .build()
            .and_then(|c| c.try_deserialize())
            .map_err(|e| ConfigError::Load(e.to_string()))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Embedded defaults, then `file`, then the environment; validated.
    pub fn load(file: Option<&Path>) -> Result<Self, ConfigError> {
        let mut b = config::Config::builder().add_source(config::File::from_str(
            DEFAULTS_TOML,
            config::FileFormat::Toml,
        ));
        if let Some(f) = file {
            b = b.add_source(
                config::File::from(f)
                    .format(config::FileFormat::Toml)
                    .required(true),
            );
        }
        let b = b.add_source(
            config::Environment::with_prefix("MASSEST")
                .prefix_separator("__")
                .separator("__")
                .try_parsing(true),
        );
        let cfg: Self = b
            .build()
            .and_then(|c| c.try_deserialize())
            .map_err(|e| ConfigError::Load(explain(e.to_string())))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks every range and every rule between keys ([`keys`]), and
    /// the addresses; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (key, addr) in std::iter::once(("link.connect", &self.link.connect))
            .chain(self.link.outputs.iter().map(|o| ("link.outputs", o)))
        {
            if !valid_address(addr) {
                return Err(ConfigError::Range {
                    key,
                    value: addr.clone(),
                    range: "udpin:, udpout:, tcpin:, tcpout:HOST:PORT or serial:DEVICE:BAUD".into(),
                });
            }
        }
        if self.signing.require_signed && self.signing.key_file.is_empty() {
            return Err(ConfigError::Range {
                key: "signing.require_signed",
                value: "true".into(),
                range: "false unless signing.key_file is set".into(),
            });
        }
        keys::check(self)
    }
}

/// The values of each enumeration key, for an error a person can act on
/// (serde says "enum LandAction does not have variant constructor x").
const ENUMS: [(&str, &str, &str); 3] = [
    ("LandAction", "alerts.land_action", "\"none\" or \"land\""),
    (
        "ImuSource",
        "input.imu_source",
        "\"auto\", \"raw_imu\", \"scaled_imu\", \"scaled_imu2\", \"scaled_imu3\", \"highres_imu\", \"sensor_combined\", \"vehicle_imu\", \"sensor_gyro\" or \"imu\"",
    ),
    (
        "ReferenceSource",
        "input.reference_source",
        "\"rc_channels\", \"manual_control\", \"attitude_target\", \"nav_controller_output\", \"manual_control_setpoint\", \"vehicle_attitude_setpoint\", \"vehicle_rates_setpoint\", \"rcin\", \"att\", \"auto\", \"position_target_local_ned\", \"trajectory_setpoint\", \"ntun\" or \"pscn\"",
    ),
];

fn explain(e: String) -> String {
    for (ty, key, values) in ENUMS {
        if e.contains(&format!("enum {ty} ")) {
            let given = e
                .split("variant constructor ")
                .nth(1)
                .and_then(|r| r.split_whitespace().next())
                .unwrap_or("?");
            return format!("{key} must be {values}, not \"{given}\"");
        }
    }
    e
}

/// A link address as rust-mavlink and MAVProxy spell it.
pub fn valid_address(addr: &str) -> bool {
    let Some((proto, rest)) = addr.split_once(':') else {
        return false;
    };
    match proto {
        "udpin" | "udpout" | "tcpin" | "tcpout" => rest
            .rsplit_once(':')
            .is_some_and(|(host, port)| !host.is_empty() && port.parse::<u16>().is_ok()),
        "serial" => rest
            .rsplit_once(':')
            .is_some_and(|(dev, baud)| !dev.is_empty() && baud.parse::<u32>().is_ok_and(|b| b > 0)),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_defaults_load_and_validate() {
        let c = Config::load(None).unwrap();
        assert_eq!(c.alerts.max_mass_kg, 0.55);
        assert_eq!(c.alerts.land_action, LandAction::None);
        assert_eq!(c.estimator.window_s, 60.0);
        assert_eq!(c.link.connect, "udpin:127.0.0.1:14550");
    }

    #[test]
    fn addresses_are_checked() {
        for ok in [
            "udpin:0.0.0.0:14550",
            "tcpout:127.0.0.1:5760",
            "serial:/dev/ttyAMA0:921600",
        ] {
            assert!(valid_address(ok), "{ok}");
        }
        for bad in [
            "udp:1.2.3.4:5",
            "udpin:1.2.3.4",
            "serial:/dev/ttyS0:fast",
            "tcpin::5760",
        ] {
            assert!(!valid_address(bad), "{bad}");
        }
    }

    #[test]
    fn file_overrides_and_bad_values_name_the_key() {
        let dir = std::env::temp_dir().join(format!("massest-cfg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = dir.join("good.toml");
        std::fs::write(&good, "[alerts]\nmax_mass_kg = 0.7\n").unwrap();
        assert_eq!(Config::load(Some(&good)).unwrap().alerts.max_mass_kg, 0.7);
        let bad = dir.join("bad.toml");
        std::fs::write(&bad, "[alerts]\nconfidence = 1.5\n").unwrap();
        let e = Config::load(Some(&bad)).unwrap_err().to_string();
        assert!(e.contains("alerts.confidence"), "{e}");
        let unknown = dir.join("unknown.toml");
        std::fs::write(&unknown, "[alerts]\nmax_mass = 0.7\n").unwrap();
        let e = Config::load(Some(&unknown)).unwrap_err().to_string();
        assert!(e.contains("max_mass"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
