//! MAVLink messages to the SI events the gate and the pipeline take.
//!
//! IMU: RAW_IMU and SCALED_IMU/2/3 (ArduPilot: milli-g, milli-rad/s),
//! HIGHRES_IMU (PX4: m/s^2, rad/s), FRD axes, the sample's own time
//! (`time_usec` or `time_boot_ms`). The source is the configured one, else
//! the first that streams. Reference: RC_CHANNELS (configurable channels
//! and PWM range), MANUAL_CONTROL, ATTITUDE_TARGET, NAV_CONTROLLER_OUTPUT or
//! POSITION_TARGET_LOCAL_NED (the target velocity `vx`, `vy` differenced,
//! at the ATTITUDE heading, as the tilt it asks for:
//! [`crate::nav_reference`]); under `auto` the HEARTBEAT's `custom_mode`
//! picks RC_CHANNELS or the target ([`crate::flight_mode`]).
//! Flight state: the autopilot's HEARTBEAT (armed) and EXTENDED_SYS_STATE.
//! The thrust channel's messages are [`super::decode_thrust`]'s.
//! Only the vehicle's system is used (configured, or learned from the first
//! autopilot heartbeat); everything from other systems is counted and dropped.

use super::dialect::{MavAutopilot, MavLandedState, MavMessage, MavModeFlag, MavType};
pub use crate::config::{ImuSource, ReferenceFamily, ReferenceSource};
use crate::gate::ImuSample;
use crate::thrust_inputs::{Battery, Climb, Demand, MotorOutputs, ThrustParam};
use serde::Serialize;

use crate::flight_mode;
use crate::nav_reference::TargetQuantity;
use crate::units::{G0, roll_pitch_of_quat, stick_of_pwm};

/// Decoder settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecoderConfig {
    /// Vehicle system id; 0 learns it from the first autopilot heartbeat.
    pub system_id: u8,
    /// IMU message.
    pub imu: ImuSource,
    /// IMU instance of an onboard log.
    pub imu_instance: u8,
    /// Reference message.
    pub reference: ReferenceSource,
    /// RC channel of the roll stick (1-based).
    pub rc_roll_channel: u8,
    /// RC channel of the pitch stick (1-based).
    pub rc_pitch_channel: u8,
    /// PWM at full left / forward, us.
    pub rc_min_us: u16,
    /// PWM at full right / back, us.
    pub rc_max_us: u16,
}

/// What one message means to the estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// An IMU sample.
    Imu(ImuSample),
    /// The pilot's reference: roll and pitch, normalised sticks or rad.
    Reference {
        /// Roll reference.
        roll: f64,
        /// Pitch reference.
        pitch: f64,
    },
    /// The autopilot's armed state.
    Armed(bool),
    /// The autopilot says it is on the ground (true) or in the air (false).
    Landed(bool),
    /// Under `input.reference_source = "auto"`: the flight mode changed
    /// which signal is exogenous ([`crate::flight_mode`]); the segment
    /// splits and the reference waits for the new signal.
    ReferenceMode(crate::flight_mode::ModeReference),
    /// Output channels (motor PWMs or fractions): the thrust channel.
    Motors(MotorOutputs),
    /// A collective thrust demand.
    Demand(Demand),
    /// A battery reading.
    Battery(Battery),
    /// The autopilot's climb rate (the thrust channel's inflow).
    Climb(Climb),
    /// A parameter of the thrust curve or the motor outputs.
    Param(ThrustParam, f64),
    /// PX4's hover thrust estimate, 0..1 (a cross-check).
    HoverThrust(f64),
}

/// Counters of what the decoder dropped.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct DecodeCounters {
    /// Messages from systems other than the vehicle.
    pub other_system: u64,
    /// IMU messages of a source not selected.
    pub other_imu_source: u64,
    /// Messages before the vehicle's system was known.
    pub before_vehicle: u64,
    /// RC messages without the configured channels.
    pub bad_reference: u64,
    /// Onboard-log records of a message or topic massest reads whose
    /// format lacks a field it needs (none of them becomes a sample).
    pub missing_fields: u64,
}

/// The vehicle as its autopilot's heartbeat introduced it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VehicleId {
    /// MAVLink system id.
    pub system: u8,
    /// The autopilot's component id.
    pub component: u8,
    /// The autopilot is PX4 (it streams HIGHRES_IMU), else ArduPilot or another.
    pub px4: bool,
}

/// The decoder's state.
#[derive(Debug, Clone, PartialEq)]
pub struct Decoder {
    cfg: DecoderConfig,
    system: Option<u8>,
    autopilot_component: Option<u8>,
    px4: bool,
    imu: Option<ImuSource>,
    nav: crate::nav_reference::NavTilt,
    mode: crate::flight_mode::ModeSelect,
    /// A mode change decoded with a heartbeat's armed state, for the
    /// caller to apply after it ([`Self::take_pending`]).
    pending: Option<Event>,
    /// What was dropped.
    pub counters: DecodeCounters,
}

impl Decoder {
    /// A decoder.
    pub fn new(cfg: DecoderConfig) -> Self {
        Self {
            system: (cfg.system_id != 0).then_some(cfg.system_id),
            imu: cfg.imu.mavlink(),
            nav: crate::nav_reference::NavTilt::new(),
            mode: crate::flight_mode::ModeSelect::default(),
            pending: None,
            cfg,
            autopilot_component: None,
            px4: false,
            counters: DecodeCounters::default(),
        }
    }

    /// The vehicle's system id, once known.
    pub fn system_id(&self) -> Option<u8> {
        self.system
    }

    /// The vehicle, once its autopilot's heartbeat has been heard.
    pub fn vehicle(&self) -> Option<VehicleId> {
        Some(VehicleId {
            system: self.system?,
            component: self.autopilot_component?,
            px4: self.px4,
        })
    }

    /// The IMU message in use (configured, or the first that streamed).
    pub fn imu_source(&self) -> Option<ImuSource> {
        self.imu
    }

    /// Decodes one message from `(system, component)`.
    pub fn decode(&mut self, system: u8, component: u8, msg: &MavMessage) -> Option<Event> {
        if let MavMessage::HEARTBEAT(h) = msg {
            let autopilot = h.autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID
                && !matches!(
                    h.mavtype,
                    MavType::MAV_TYPE_GCS | MavType::MAV_TYPE_ONBOARD_CONTROLLER
                );
            if autopilot && self.system.is_none() {
                self.system = Some(system);
            }
            if autopilot && self.system == Some(system) {
                if self.autopilot_component.is_none() {
                    self.autopilot_component = Some(component);
                    self.px4 = h.autopilot == MavAutopilot::MAV_AUTOPILOT_PX4;
                }
                if self.autopilot_component == Some(component) {
                    if self.cfg.reference.by_mode() {
                        self.heartbeat_mode(h.custom_mode);
                    }
                    return Some(Event::Armed(
                        h.base_mode
                            .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
                    ));
                }
            }
            if self.system != Some(system) {
                self.counters.other_system += 1;
            }
            return None;
        }
        match self.system {
            None => {
                self.counters.before_vehicle += 1;
                return None;
            }
            Some(s) if s != system => {
                self.counters.other_system += 1;
                return None;
            }
            _ => {}
        }
        if let Some((source, sample)) = imu(msg) {
            let chosen = *self.imu.get_or_insert(source);
            if chosen != source {
                self.counters.other_imu_source += 1;
                return None;
            }
            return Some(Event::Imu(sample));
        }
        let nav = self.cfg.reference.reads(ReferenceFamily::NavTarget);
        match msg {
            MavMessage::ATTITUDE(a) if nav => self.nav.set_yaw(f64::from(a.yaw)),
            MavMessage::POSITION_TARGET_LOCAL_NED(t) if nav => {
                let v = [f64::from(t.vx), f64::from(t.vy)];
                let t_s = f64::from(t.time_boot_ms) * 1e-3;
                let (roll, pitch) = self.nav.target(t_s, TargetQuantity::Velocity, v)?;
                let by_mode = self.cfg.reference.by_mode();
                return self
                    .mode
                    .passes(by_mode, true)
                    .then_some(Event::Reference { roll, pitch });
            }
            MavMessage::RC_CHANNELS(_)
                if !self.mode.passes(self.cfg.reference.by_mode(), false) =>
            {
                return None;
            }
            _ => {}
        }
        match (msg, self.cfg.reference.family()) {
            (MavMessage::RC_CHANNELS(rc), ReferenceFamily::RcPwm) => {
                let ch = [
                    rc.chan1_raw,
                    rc.chan2_raw,
                    rc.chan3_raw,
                    rc.chan4_raw,
                    rc.chan5_raw,
                    rc.chan6_raw,
                    rc.chan7_raw,
                    rc.chan8_raw,
                ];
                let get = |c: u8| {
                    ch.get(usize::from(c).wrapping_sub(1))
                        .copied()
                        .filter(|v| *v != 0 && *v != u16::MAX)
                };
                match (
                    get(self.cfg.rc_roll_channel),
                    get(self.cfg.rc_pitch_channel),
                ) {
                    (Some(r), Some(p)) => Some(Event::Reference {
                        roll: self.stick(r),
                        pitch: self.stick(p),
                    }),
                    _ => {
                        self.counters.bad_reference += 1;
                        None
                    }
                }
            }
            (MavMessage::MANUAL_CONTROL(m), ReferenceFamily::Sticks) => Some(Event::Reference {
                roll: f64::from(m.y) / 1000.0,
                pitch: f64::from(m.x) / 1000.0,
            }),
            (MavMessage::ATTITUDE_TARGET(a), ReferenceFamily::Attitude) => {
                let (roll, pitch) = roll_pitch_of_quat(a.q.map(f64::from));
                Some(Event::Reference { roll, pitch })
            }
            (MavMessage::NAV_CONTROLLER_OUTPUT(n), ReferenceFamily::Navigation) => {
                Some(Event::Reference {
                    roll: f64::from(n.nav_roll).to_radians(),
                    pitch: f64::from(n.nav_pitch).to_radians(),
                })
            }
            (MavMessage::EXTENDED_SYS_STATE(e), _) => match e.landed_state {
                MavLandedState::MAV_LANDED_STATE_ON_GROUND => Some(Event::Landed(true)),
                MavLandedState::MAV_LANDED_STATE_IN_AIR => Some(Event::Landed(false)),
                _ => None,
            },
            _ => None,
        }
    }

    /// A heartbeat's mode under `auto` (ArduPilot's mode number, PX4's
    /// main mode): a change of its reference is passed on after the
    /// heartbeat's armed state.
    fn heartbeat_mode(&mut self, custom_mode: u32) {
        let m = if self.px4 {
            flight_mode::px4_custom_mode(custom_mode)
        } else {
            flight_mode::arducopter(i64::from(custom_mode))
        };
        if self.mode.mode(m).is_some() {
            self.nav.reset();
            self.pending = Some(Event::ReferenceMode(m));
        }
    }

    /// An event the last message carried besides the one it returned (a
    /// mode change with a heartbeat).
    pub fn take_pending(&mut self) -> Option<Event> {
        self.pending.take()
    }

    /// PWM to a stick in [-1, 1].
    fn stick(&self, pwm: u16) -> f64 {
        stick_of_pwm(
            f64::from(pwm),
            f64::from(self.cfg.rc_min_us),
            f64::from(self.cfg.rc_max_us),
        )
    }
}

fn milli(time_us: u64, acc: [i16; 3], gyro: [i16; 3]) -> ImuSample {
    let sat = |v: i16| v == i16::MAX || v == i16::MIN;
    ImuSample {
        t_us: time_us,
        accel: acc.map(|v| f64::from(v) * G0 / 1000.0),
        gyro: gyro.map(|v| f64::from(v) / 1000.0),
        saturated: acc.iter().chain(&gyro).any(|v| sat(*v)),
    }
}

/// SCALED_IMU, SCALED_IMU2 and SCALED_IMU3 are three types with the same fields.
macro_rules! scaled {
    ($source:expr, $m:expr) => {
        (
            $source,
            milli(
                u64::from($m.time_boot_ms) * 1000,
                [$m.xacc, $m.yacc, $m.zacc],
                [$m.xgyro, $m.ygyro, $m.zgyro],
            ),
        )
    };
}

fn imu(msg: &MavMessage) -> Option<(ImuSource, ImuSample)> {
    Some(match msg {
        MavMessage::RAW_IMU(m) => (
            ImuSource::RawImu,
            milli(
                m.time_usec,
                [m.xacc, m.yacc, m.zacc],
                [m.xgyro, m.ygyro, m.zgyro],
            ),
        ),
        MavMessage::SCALED_IMU(m) => scaled!(ImuSource::ScaledImu, m),
        MavMessage::SCALED_IMU2(m) => scaled!(ImuSource::ScaledImu2, m),
        MavMessage::SCALED_IMU3(m) => scaled!(ImuSource::ScaledImu3, m),
        MavMessage::HIGHRES_IMU(m) => (
            ImuSource::HighresImu,
            ImuSample {
                t_us: m.time_usec,
                accel: [m.xacc, m.yacc, m.zacc].map(f64::from),
                gyro: [m.xgyro, m.ygyro, m.zgyro].map(f64::from),
                saturated: false,
            },
        ),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mavlink::dialect::{HEARTBEAT_DATA, RAW_IMU_DATA, RC_CHANNELS_DATA};

    fn heartbeat(armed: bool) -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: if armed {
                MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
            } else {
                MavModeFlag::empty()
            },
            ..Default::default()
        })
    }

    #[test]
    fn learns_the_vehicle_and_converts_units() {
        let mut d = Decoder::new(crate::settings::reader(&crate::settings::defaults()).decoder);
        let imu = MavMessage::RAW_IMU(RAW_IMU_DATA {
            time_usec: 42,
            xacc: 1000,
            xgyro: -500,
            zacc: i16::MIN,
            ..Default::default()
        });
        assert_eq!(d.decode(1, 1, &imu), None, "before the vehicle is known");
        assert_eq!(d.decode(1, 1, &heartbeat(true)), Some(Event::Armed(true)));
        let Some(Event::Imu(s)) = d.decode(1, 1, &imu) else {
            panic!()
        };
        assert_eq!(s.t_us, 42);
        assert!((s.accel[0] - 9.80665).abs() < 1e-12 && (s.gyro[0] + 0.5).abs() < 1e-12);
        assert!(s.saturated);
        assert_eq!(d.decode(2, 1, &imu), None);
        assert_eq!(d.counters.other_system, 1);
        let rc = MavMessage::RC_CHANNELS(RC_CHANNELS_DATA {
            chan1_raw: 2000,
            chan2_raw: 1250,
            ..Default::default()
        });
        assert_eq!(
            d.decode(1, 1, &rc),
            Some(Event::Reference {
                roll: 1.0,
                pitch: -0.5
            })
        );
    }

    #[test]
    fn ground_station_heartbeats_do_not_define_the_vehicle() {
        let mut d = Decoder::new(crate::settings::reader(&crate::settings::defaults()).decoder);
        let gcs = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            mavtype: MavType::MAV_TYPE_GCS,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            ..Default::default()
        });
        assert_eq!(d.decode(255, 190, &gcs), None);
        assert_eq!(d.system_id(), None);
        d.decode(1, 1, &heartbeat(false));
        assert_eq!(d.system_id(), Some(1));
    }
}
