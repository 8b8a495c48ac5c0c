//! A simulated flight as a real autopilot would log it.
//!
//! HEARTBEAT at 1 Hz (disarmed on the ground for a few seconds, then
//! armed, disarmed again after landing), RAW_IMU at the sample rate in
//! ArduPilot units (milli-g, milli-rad/s) on FRD axes with the sensor's own
//! boot time (and, where the flight has a vertical channel, its messages:
//! [`super::flight_log_vertical`]), ATTITUDE and RC_CHANNELS at 50 Hz (channel 1 the roll stick,
//! channel 2 the pitch stick, 1500 +- 500 us for +-45 degrees). On the
//! ground the IMU reads its biases and gravity, so that the gate can
//! estimate the biases as in the paper.

use super::dialect::{
    ATTITUDE_DATA, HEARTBEAT_DATA, MavAutopilot, MavMessage, MavModeFlag, MavState, MavType,
    RAW_IMU_DATA, RC_CHANNELS_DATA,
};
use super::flight_log_vertical::{
    BATTERY_RATE_HZ, SERVO_RATE_HZ, battery_messages, climb_message, param_messages, servo_outputs,
};
use crate::sim::{Flight, Scenario};
use crate::thrust_curve::ThrustCurve;
use ::mavlink::MavlinkVersion;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// 2026-01-01T00:00:00Z, the log's first timestamp, us.
pub const LOG_EPOCH_US: u64 = 1_767_225_600_000_000;
/// The autopilot's boot time at the first record, us.
pub const BOOT_OFFSET_US: u64 = 10_000_000;
/// Standard gravity, m/s^2.
const G0: f64 = 9.80665;
/// Stick range: 500 us of PWM per 45 degrees.
pub const STICK_RAD: f64 = std::f64::consts::FRAC_PI_4;

/// How the flight is logged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogOptions {
    /// Seconds on the ground before take-off and after landing.
    pub ground_s: f64,
    /// RC and ATTITUDE rate, Hz.
    pub rc_rate_hz: f64,
    /// Frame version.
    pub version: MavlinkVersion,
    /// Vehicle system id.
    pub system_id: u8,
    /// The thrust curve whose parameters a flight with a vertical channel
    /// reports (PARAM_VALUE; [`super::flight_log_vertical`]).
    pub curve: ThrustCurve,
}

impl Default for LogOptions {
    fn default() -> Self {
        Self {
            ground_s: 5.0,
            rc_rate_hz: 50.0,
            version: MavlinkVersion::V2,
            system_id: 1,
            curve: ThrustCurve::ARDUPILOT_DEFAULT,
        }
    }
}

/// An ArduCopter quadrotor's heartbeat, armed or not.
pub fn heartbeat(armed: bool) -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        base_mode: if armed {
            MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED | MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        } else {
            MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        },
        system_status: if armed {
            MavState::MAV_STATE_ACTIVE
        } else {
            MavState::MAV_STATE_STANDBY
        },
        mavlink_version: 3,
    })
}

fn i16_of(v: f64) -> i16 {
    v.round().clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
}

fn pwm(reference: f64) -> u16 {
    (1500.0 + 500.0 * reference / STICK_RAD)
        .round()
        .clamp(800.0, 2200.0) as u16
}

/// The messages an autopilot would send during `flight`, in order, with
/// their time in microseconds since the first (ground) message. The
/// sequence is the same whether it goes to a tlog or over a link.
pub fn flight_messages<'a>(
    scenario: &'a Scenario,
    flight: &'a Flight,
    opts: &LogOptions,
) -> impl Iterator<Item = (u64, MavMessage)> + 'a {
    let ts = scenario.ts;
    let ground = (opts.ground_s / ts).round() as usize;
    let n = flight.roll.len();
    let total = ground + n + ground;
    let rc_every = ((1.0 / opts.rc_rate_hz) / ts).round().max(1.0) as usize;
    let hb_every = (1.0 / ts).round().max(1.0) as usize;
    let every = |hz: f64| ((1.0 / hz) / ts).round().max(1.0) as usize;
    let (servo_every, battery_every) = (every(SERVO_RATE_HZ), every(BATTERY_RATE_HZ));
    let vertical = flight.vertical.as_ref();
    let curve = opts.curve;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(scenario.seed ^ 0x005E_ED0F_6E0D);
    let noise = Normal::new(0.0, 0.01).expect("valid sd");
    (0..total).flat_map(move |k| {
        let t_us = (k as f64 * ts * 1e6).round() as u64;
        let flying = k >= ground && k < ground + n;
        let i = k.saturating_sub(ground).min(n - 1);
        let mut out = Vec::with_capacity(4);
        if k % hb_every == 0 {
            out.push((t_us, heartbeat(flying)));
        }
        if let Some(v) = vertical.filter(|_| k == 0) {
            out.extend(param_messages(&curve, v.motor_count).map(|m| (t_us, m)));
        }
        // FRD: roll axis is (gyro x, -accel y), pitch axis (gyro y, +accel x)
        let (mut gyro, mut acc) = ([0.0; 3], [0.0, 0.0, -G0]);
        if flying {
            gyro[0] = flight.roll.gyro[i];
            acc[1] = -flight.roll.accel[i];
            if let Some(f) = vertical.and_then(|v| v.specific_force.get(i)) {
                acc[2] = -f;
            }
            if let Some(p) = &flight.pitch {
                gyro[1] = p.gyro[i];
                acc[0] = p.accel[i];
            }
        } else {
            gyro[0] = scenario.gyro_bias + noise.sample(&mut rng);
            gyro[1] = noise.sample(&mut rng)
                + if flight.pitch.is_some() {
                    scenario.gyro_bias
                } else {
                    0.0
                };
            acc[1] = -scenario.accel_bias + noise.sample(&mut rng);
            acc[0] = noise.sample(&mut rng);
        }
        // the motors and battery before the IMU sample of the same instant
        if let Some(v) = vertical {
            if k % servo_every == 0 {
                let boot_us = (BOOT_OFFSET_US + t_us) as u32;
                out.push((t_us, servo_outputs(v, flying.then_some(i), boot_us)));
            }
            // no battery messages for a series without a voltage
            if k % battery_every == 0 && !v.voltage_v.is_empty() {
                out.extend(battery_messages(v, i).map(|m| (t_us, m)));
            }
            if k % battery_every == 0 {
                let boot_ms = ((BOOT_OFFSET_US + t_us) / 1000) as u32;
                out.extend(climb_message(v, flying.then_some(i), boot_ms).map(|m| (t_us, m)));
            }
        }
        out.push((
            t_us,
            MavMessage::RAW_IMU(RAW_IMU_DATA {
                time_usec: BOOT_OFFSET_US + t_us,
                xacc: i16_of(acc[0] / G0 * 1000.0),
                yacc: i16_of(acc[1] / G0 * 1000.0),
                zacc: i16_of(acc[2] / G0 * 1000.0),
                xgyro: i16_of(gyro[0] * 1000.0),
                ygyro: i16_of(gyro[1] * 1000.0),
                zgyro: i16_of(gyro[2] * 1000.0),
                ..Default::default()
            }),
        ));
        if k % rc_every == 0 {
            let (roll_ref, pitch_ref) = if flying {
                (
                    flight.roll.reference[i],
                    flight.pitch.as_ref().map_or(0.0, |p| p.reference[i]),
                )
            } else {
                (0.0, 0.0)
            };
            let boot_ms = ((BOOT_OFFSET_US + t_us) / 1000) as u32;
            out.push((
                t_us,
                MavMessage::ATTITUDE(ATTITUDE_DATA {
                    time_boot_ms: boot_ms,
                    roll: if flying {
                        flight.roll_angle[i] as f32
                    } else {
                        0.0
                    },
                    pitch: match (&flight.pitch_angle, flying) {
                        (Some(a), true) => a[i] as f32,
                        _ => 0.0,
                    },
                    rollspeed: gyro[0] as f32,
                    pitchspeed: gyro[1] as f32,
                    ..Default::default()
                }),
            ));
            out.push((
                t_us,
                MavMessage::RC_CHANNELS(RC_CHANNELS_DATA {
                    time_boot_ms: boot_ms,
                    chan1_raw: pwm(roll_ref),
                    chan2_raw: pwm(pitch_ref),
                    chan3_raw: 1500,
                    chan4_raw: 1500,
                    chancount: 8,
                    rssi: 255,
                    ..Default::default()
                }),
            ));
        }
        out
    })
}

/// The log time of take-off, s since the first record: the same in every
/// format the flight is written in.
pub fn takeoff_s(scenario: &Scenario, opts: &LogOptions) -> f64 {
    (opts.ground_s / scenario.ts).round() * scenario.ts
}

/// The simulated heartbeat says armed.
pub fn is_armed(h: &HEARTBEAT_DATA) -> bool {
    h.base_mode
        .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED)
}
