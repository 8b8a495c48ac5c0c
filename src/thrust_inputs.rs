//! The thrust channel's inputs as every format gives them, before they are
//! held at the IMU samples ([`crate::vertical_hold`]): motor outputs (a
//! PWM or a fraction per output channel), a collective thrust demand, the
//! battery, and the parameters that say how a command becomes thrust.
//! Plain data, so that the MAVLink, DataFlash and ULog decoders share it.
//!
//! | input | MAVLink | DataFlash | ULog |
//! | --- | --- | --- | --- |
//! | motor PWMs | SERVO_OUTPUT_RAW, ACTUATOR_OUTPUT_STATUS | RCOU `C1..C14` (`Ch1..`, `Chan1..` in 3.2/3.3) | actuator_outputs `output[]`, `noutputs` |
//! | motor fractions | | | actuator_motors `control[]` (0..1, NaN unused) |
//! | demand | ATTITUDE_TARGET `thrust`, VFR_HUD `throttle` % | CTUN `ThO` (`ThrOut` 0..1000 in 3.2/3.3) | actuator_controls_0 `control[3]`, vehicle_thrust_setpoint `-xyz[2]` |
//! | battery | SYS_STATUS (mV, cA), BATTERY_STATUS (cells mV, cA) | BAT `Volt`, `Curr` (instance 0), CURR (V and A, centi-units in 3.2/3.3) | battery_status `voltage_v` (`voltage_filtered_v`), `current_a` |
//! | parameters | PARAM_VALUE | PARM | the header's parameters |
//! | climb rate | LOCAL_POSITION_NED `-vz`, VFR_HUD `climb` (m/s) | CTUN `CRt` (cm/s as an integer column, m/s as a float) | vehicle_local_position `-vz` where `v_z_valid` |
//!
//! A climb rate logged in the same record as the demand (CTUN, VFR_HUD)
//! travels with it ([`Demand::climb`]); one in its own message is a
//! [`Climb`].

/// Most output channels a motor-output record carries.
pub const MAX_CHANNELS: usize = 16;

/// What the values of a [`MotorOutputs`] are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OutputUnit {
    /// PWM pulse widths, us, of the output channels in order (servo 1
    /// first): which are motors, and their range, the parameters say.
    Pwm,
    /// Fractions of the motors' range, 0..1, motor 1 first (PX4's
    /// actuator_motors): preferred over PWMs where both are logged, since
    /// they need no output range.
    Fraction,
}

/// One record of output channels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorOutputs {
    /// The channels' values; the first `count` are given.
    pub values: [f32; MAX_CHANNELS],
    /// Channels given.
    pub count: u8,
    /// What `values` are.
    pub unit: OutputUnit,
}

impl MotorOutputs {
    /// Outputs from the channels' values (at most [`MAX_CHANNELS`]).
    pub fn new(unit: OutputUnit, channels: impl IntoIterator<Item = f32>) -> Self {
        let mut values = [f32::NAN; MAX_CHANNELS];
        let mut count = 0;
        for (slot, v) in values.iter_mut().zip(channels) {
            *slot = v;
            count += 1;
        }
        Self {
            values,
            count,
            unit,
        }
    }

    /// The given channels.
    pub fn channels(&self) -> &[f32] {
        &self.values[..usize::from(self.count).min(MAX_CHANNELS)]
    }
}

/// Where a collective thrust demand comes from (a log may carry several:
/// the first one seen is used, so that two are never interleaved).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DemandSource {
    /// MAVLink ATTITUDE_TARGET `thrust`.
    AttitudeTarget,
    /// MAVLink VFR_HUD `throttle`.
    VfrHud,
    /// DataFlash CTUN `ThO` / `ThrOut`.
    Ctun,
    /// ULog actuator_controls_0 `control[3]`.
    ActuatorControls,
    /// ULog vehicle_thrust_setpoint `-xyz[2]`.
    ThrustSetpoint,
}

/// A collective thrust demand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Demand {
    /// The demand, 0 (none) to 1 (full).
    pub value: f64,
    /// Its message.
    pub source: DemandSource,
    /// The climb rate the same record carries (CTUN `CRt`, VFR_HUD `climb`).
    pub climb: Option<Climb>,
}

/// Where a climb rate comes from (the first one seen is used).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ClimbSource {
    /// DataFlash CTUN `CRt`.
    Ctun,
    /// MAVLink VFR_HUD `climb`.
    VfrHud,
    /// MAVLink LOCAL_POSITION_NED `-vz`.
    LocalPositionNed,
    /// ULog vehicle_local_position `-vz`.
    VehicleLocalPosition,
}

/// The autopilot's climb rate estimate (its navigation filter's or the
/// barometer's): the thrust channel's inflow regressor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Climb {
    /// Climb rate, up positive, m/s.
    pub m_s: f64,
    /// Its message.
    pub source: ClimbSource,
}

/// Where a battery reading comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BatterySource {
    /// MAVLink SYS_STATUS.
    SysStatus,
    /// MAVLink BATTERY_STATUS (id 0).
    BatteryStatus,
    /// DataFlash BAT (instance 0).
    Bat,
    /// DataFlash CURR.
    Curr,
    /// ULog battery_status (the first instance).
    BatteryStatusTopic,
}

/// A battery reading; None where the message says unknown.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Battery {
    /// Terminal voltage, V.
    pub voltage_v: Option<f32>,
    /// Current, A.
    pub current_a: Option<f32>,
    /// Its message.
    pub source: BatterySource,
}

/// The parameters that say which outputs are motors and how their command
/// becomes thrust, by their names in ArduPilot and PX4.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ThrustParam {
    /// MOT_THST_EXPO.
    ThstExpo,
    /// MOT_SPIN_MIN.
    SpinMin,
    /// MOT_SPIN_MAX.
    SpinMax,
    /// MOT_PWM_MIN (0: RC3_MIN).
    MotPwmMin,
    /// MOT_PWM_MAX (0: RC3_MAX).
    MotPwmMax,
    /// RC3_MIN: the throttle channel's range, ArduPilot's motor range where
    /// MOT_PWM_MIN is 0 or absent.
    Rc3Min,
    /// RC3_MAX.
    Rc3Max,
    /// MOT_BAT_VOLT_MAX.
    BatVoltMax,
    /// MOT_BAT_VOLT_MIN.
    BatVoltMin,
    /// PX4's THR_MDL_FAC.
    ThrMdlFac,
    /// PX4's PWM_MAIN_MIN.
    PwmMainMin,
    /// PX4's PWM_MAIN_MAX.
    PwmMainMax,
    /// ArduPilot's SERVOn_FUNCTION of channel n (1-based): 33 to 40 are
    /// motors 1 to 8.
    ServoFunction(u8),
    /// ArduPilot's FRAME_CLASS (1 quad, 2 hexa, 3 octa, 4 octa-quad, 5 Y6, 7 tri).
    FrameClass,
    /// PX4's CA_ROTOR_COUNT.
    RotorCount,
    /// The MAV_TYPE (PX4's parameter, or the heartbeat's type): 2 quad,
    /// 13 hexa, 14 octo, 15 tri.
    VehicleType,
}

impl ThrustParam {
    /// The parameter of a name, if it is one of these.
    pub fn of_name(name: &str) -> Option<Self> {
        Some(match name {
            "MOT_THST_EXPO" => Self::ThstExpo,
            "MOT_SPIN_MIN" => Self::SpinMin,
            "MOT_SPIN_MAX" => Self::SpinMax,
            "MOT_PWM_MIN" => Self::MotPwmMin,
            "MOT_PWM_MAX" => Self::MotPwmMax,
            "RC3_MIN" => Self::Rc3Min,
            "RC3_MAX" => Self::Rc3Max,
            "MOT_BAT_VOLT_MAX" => Self::BatVoltMax,
            "MOT_BAT_VOLT_MIN" => Self::BatVoltMin,
            "THR_MDL_FAC" => Self::ThrMdlFac,
            "PWM_MAIN_MIN" => Self::PwmMainMin,
            "PWM_MAIN_MAX" => Self::PwmMainMax,
            "FRAME_CLASS" => Self::FrameClass,
            "CA_ROTOR_COUNT" => Self::RotorCount,
            "MAV_TYPE" => Self::VehicleType,
            _ => {
                let n = name.strip_prefix("SERVO")?.strip_suffix("_FUNCTION")?;
                return n
                    .parse::<u8>()
                    .ok()
                    .filter(|n| (1..=MAX_CHANNELS as u8).contains(n))
                    .map(Self::ServoFunction);
            }
        })
    }

    /// The names a daemon asks the autopilot for (PARAM_REQUEST_READ):
    /// the curve's and the motor range's, ArduPilot's and PX4's.
    pub const REQUESTED: [&'static str; 11] = [
        "MOT_THST_EXPO",
        "MOT_SPIN_MIN",
        "MOT_SPIN_MAX",
        "MOT_PWM_MIN",
        "MOT_PWM_MAX",
        "MOT_BAT_VOLT_MAX",
        "MOT_BAT_VOLT_MIN",
        "FRAME_CLASS",
        "THR_MDL_FAC",
        "PWM_MAIN_MIN",
        "PWM_MAIN_MAX",
    ];
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameter_names() {
        assert_eq!(
            ThrustParam::of_name("MOT_THST_EXPO"),
            Some(ThrustParam::ThstExpo)
        );
        assert_eq!(
            ThrustParam::of_name("SERVO14_FUNCTION"),
            Some(ThrustParam::ServoFunction(14))
        );
        assert_eq!(ThrustParam::of_name("SERVO17_FUNCTION"), None);
        assert_eq!(ThrustParam::of_name("SERVO_FUNCTION"), None);
        assert_eq!(ThrustParam::of_name("MOT_THST_HOVER"), None);
        for n in ThrustParam::REQUESTED {
            assert!(ThrustParam::of_name(n).is_some(), "{n}");
        }
    }

    #[test]
    fn outputs_keep_at_most_sixteen_channels() {
        let m = MotorOutputs::new(OutputUnit::Pwm, (0..20).map(|v| v as f32));
        assert_eq!(m.count, 16);
        assert_eq!(m.channels()[15], 15.0);
    }
}
