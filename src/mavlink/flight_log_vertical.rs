//! The vertical (thrust) channel of a simulated flight as an ArduCopter
//! streams it, for [`super::flight_log::flight_messages`] where the flight
//! has one ([`crate::sim::Flight::vertical`]):
//!
//! | message | rate | content |
//! | --- | --- | --- |
//! | PARAM_VALUE | once, first | the curve's parameters ([`curve_params`]) |
//! | SERVO_OUTPUT_RAW | 50 Hz | motors on servo 1 to `motor_count`, `PWM = 1000 + 1000 x` us (`x` the output fraction; 1000 on the ground) |
//! | SYS_STATUS, BATTERY_STATUS | 10 Hz | voltage (mV; BATTERY_STATUS the whole pack in `voltages[0]`), current (cA) |
//! | LOCAL_POSITION_NED | 10 Hz | `vz = -climb rate` (m/s, NED), where the series has one |
//! | RAW_IMU `zacc` | the IMU rate | `-specific_force` in milli-g in flight (instead of `-g`) |
//!
//! The onboard logs ([`crate::logs::simulated`]) carry the same values in
//! their own messages and topics.

use super::dialect::{
    BATTERY_STATUS_DATA, LOCAL_POSITION_NED_DATA, MavBatteryFunction, MavMessage, MavParamType,
    PARAM_VALUE_DATA, SERVO_OUTPUT_RAW_DATA, SYS_STATUS_DATA,
};
use crate::sample::VerticalSeries;
use crate::thrust_curve::ThrustCurve;

/// Motor outputs' rate, Hz.
pub const SERVO_RATE_HZ: f64 = 50.0;
/// Battery messages' rate, Hz.
pub const BATTERY_RATE_HZ: f64 = 10.0;
/// The motors' PWM range, us (MOT_PWM_MIN, MOT_PWM_MAX).
pub const PWM_RANGE: (f64, f64) = (1000.0, 2000.0);

/// ArduPilot's FRAME_CLASS of a motor count (quad, hexa, octa).
fn frame_class(motors: u8) -> f32 {
    match motors {
        6 => 2.0,
        8 => 3.0,
        _ => 1.0,
    }
}

/// The parameters of `curve` and the motor range, by ArduPilot's names.
pub fn curve_params(curve: &ThrustCurve, motors: u8) -> [(&'static str, f32); 7] {
    [
        ("MOT_THST_EXPO", curve.expo as f32),
        ("MOT_SPIN_MIN", curve.spin_min as f32),
        ("MOT_SPIN_MAX", curve.spin_max as f32),
        ("MOT_PWM_MIN", PWM_RANGE.0 as f32),
        ("MOT_PWM_MAX", PWM_RANGE.1 as f32),
        ("MOT_BAT_VOLT_MAX", curve.voltage_ref_v as f32),
        ("FRAME_CLASS", frame_class(motors)),
    ]
}

/// The value an ArduCopter flying `curve` on `motors` motors answers a
/// PARAM_REQUEST_READ of `name` with: [`curve_params`], MOT_BAT_VOLT_MIN
/// (0: ArduCopter's default, no voltage compensation floor) and
/// SERVOn_FUNCTION (33 + n - 1 for the motors on servos 1 to `motors`, 0
/// for the others); None for a name it does not have (ArduPilot then
/// sends nothing).
pub fn param_value(curve: &ThrustCurve, motors: u8, name: &str) -> Option<f32> {
    if let Some((_, v)) = curve_params(curve, motors)
        .into_iter()
        .find(|(n, _)| *n == name)
    {
        return Some(v);
    }
    if name == "MOT_BAT_VOLT_MIN" {
        return Some(0.0);
    }
    let n: u8 = name
        .strip_prefix("SERVO")?
        .strip_suffix("_FUNCTION")?
        .parse()
        .ok()?;
    match n {
        1..=16 if n <= motors => Some(f32::from(32 + n)),
        1..=16 => Some(0.0),
        _ => None,
    }
}

/// The PARAM_VALUE messages of [`curve_params`].
pub fn param_messages(curve: &ThrustCurve, motors: u8) -> impl Iterator<Item = MavMessage> {
    let params = curve_params(curve, motors);
    let count = params.len() as u16;
    params
        .into_iter()
        .enumerate()
        .map(move |(i, (name, value))| {
            MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
                param_value: value,
                param_count: count,
                param_index: i as u16,
                param_id: name.into(),
                param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
            })
        })
}

/// The PWM of output fraction `x`, us.
pub fn pwm_of(x: f32) -> u16 {
    let (lo, hi) = PWM_RANGE;
    (lo + (hi - lo) * f64::from(x)).round().clamp(lo, hi) as u16
}

/// SERVO_OUTPUT_RAW of sample `i` (None: on the ground, motors at minimum).
pub fn servo_outputs(v: &VerticalSeries, i: Option<usize>, time_usec: u32) -> MavMessage {
    let n = usize::from(v.motor_count);
    let ch: [u16; 8] = std::array::from_fn(|c| match i.and_then(|i| v.motors.get(i)) {
        Some(m) if c < n => pwm_of(m[c]),
        None if c < n => pwm_of(0.0),
        _ => 0,
    });
    MavMessage::SERVO_OUTPUT_RAW(SERVO_OUTPUT_RAW_DATA {
        time_usec,
        servo1_raw: ch[0],
        servo2_raw: ch[1],
        servo3_raw: ch[2],
        servo4_raw: ch[3],
        servo5_raw: ch[4],
        servo6_raw: ch[5],
        servo7_raw: ch[6],
        servo8_raw: ch[7],
        port: 0,
    })
}

/// LOCAL_POSITION_NED of sample `i` (clamped to the series; 0 on the
/// ground), None for a series without a climb rate.
pub fn climb_message(
    v: &VerticalSeries,
    i: Option<usize>,
    time_boot_ms: u32,
) -> Option<MavMessage> {
    let last = v.climb_m_s.len().checked_sub(1)?;
    let w = i.map_or(0.0, |i| v.climb_m_s[i.min(last)]);
    Some(MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
        time_boot_ms,
        vz: -w,
        ..Default::default()
    }))
}

/// SYS_STATUS and BATTERY_STATUS of sample `i` (clamped to the series).
pub fn battery_messages(v: &VerticalSeries, i: usize) -> [MavMessage; 2] {
    let at = |s: &[f32]| s.get(i.min(s.len().saturating_sub(1))).copied();
    let mv = at(&v.voltage_v).map_or(u16::MAX, |v| {
        (v * 1000.0).round().clamp(1.0, 65534.0) as u16
    });
    let ca = at(&v.current_a).map_or(-1, |a| (a * 100.0).round().clamp(0.0, 32767.0) as i16);
    let mut voltages = [u16::MAX; 10];
    voltages[0] = mv;
    [
        MavMessage::SYS_STATUS(SYS_STATUS_DATA {
            voltage_battery: mv,
            current_battery: ca,
            battery_remaining: -1,
            ..Default::default()
        }),
        MavMessage::BATTERY_STATUS(BATTERY_STATUS_DATA {
            voltages,
            current_battery: ca,
            current_consumed: -1,
            energy_consumed: -1,
            temperature: i16::MAX,
            battery_function: MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
            battery_remaining: -1,
            ..Default::default()
        }),
    ]
}
