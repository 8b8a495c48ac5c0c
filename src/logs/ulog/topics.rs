//! PX4 topics to the events the gate takes, in SI units on FRD body axes
//! (PX4 logs both in that frame, so no axis changes):
//!
//! | topic | fields | event |
//! | --- | --- | --- |
//! | sensor_combined | `gyro_rad[0..3]` rad/s, `accelerometer_m_s2[0..3]` m/s^2, `timestamp` us; `accelerometer_clipping` (where logged) | IMU sample |
//! | vehicle_imu | `delta_angle[i]` rad / `delta_angle_dt` us, `delta_velocity[i]` m/s / `delta_velocity_dt` us, `timestamp_sample` | IMU sample |
//! | sensor_gyro, sensor_accel | `x`, `y`, `z` (rad/s, m/s^2), `timestamp_sample`: each gyro record with the latest accel | IMU sample |
//! | vehicle_status | `arming_state` (2 = armed); `nav_state` under `reference_source = "auto"` | armed; which reference ([`crate::flight_mode`]) |
//! | vehicle_land_detected | `landed` | landed |
//! | input_rc | `values[ch-1]` PWM us | reference (RC family) |
//! | manual_control_setpoint | `roll`, `pitch` (v1.14 on) or `y`, `x` (before), -1..1 | reference (sticks) |
//! | vehicle_attitude_setpoint | `q_d[0..4]`, else `roll_body`, `pitch_body` rad | reference (attitude) |
//! | vehicle_rates_setpoint | `roll`, `pitch` rad/s | reference (rates) |
//! | trajectory_setpoint (else vehicle_local_position_setpoint) | `velocity[0..2]` (v1.14 on) or `vx`, `vy` m/s north, east, differenced | reference (navigation-target family), rad ([`crate::nav_reference`]) |
//! | vehicle_local_position | `heading` (else `yaw`) rad | the heading that turns a navigation target into body axes |
//! | actuator_motors, actuator_outputs, actuator_controls_0, vehicle_thrust_setpoint, battery_status, hover_thrust_estimate | see [`super::thrust_topics`] | the thrust channel's inputs |
//!
//! Fields are found by name in the format the log itself defines, so any
//! field order, padding, nesting and array a writer chose reads alike. A
//! topic massest reads whose format lacks a field it needs is not a
//! sample: each of its records is counted in
//! [`DecodeCounters::missing_fields`], never turned into a NaN the gate
//! would count as a sensor fault.

use super::layout::{FieldRef, Layout};
use super::reader::Subscription;
use crate::config::{ImuSource, ReferenceFamily};
use crate::flight_mode::{self, ModeSelect};
use crate::gate::ImuSample;
use crate::mavlink::decode::{DecodeCounters, DecoderConfig, Event};
use crate::nav_reference::{NavTilt, TargetQuantity};
use crate::units::{roll_pitch_of_quat, stick_of_pwm};
use std::collections::HashMap;

/// The IMU topics, most preferred first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum ImuTopic {
    SensorCombined,
    VehicleImu,
    SensorGyro,
}

/// What a subscribed msg_id carries: plain offsets, copied per record.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Role {
    Combined {
        gyro: [FieldRef; 3],
        accel: [FieldRef; 3],
        clipping: Option<FieldRef>,
    },
    VehicleImu {
        angle: [FieldRef; 3],
        velocity: [FieldRef; 3],
        angle_dt: FieldRef,
        velocity_dt: FieldRef,
        sample_t: Option<FieldRef>,
    },
    Gyro {
        xyz: [FieldRef; 3],
        sample_t: Option<FieldRef>,
    },
    Accel {
        xyz: [FieldRef; 3],
    },
    /// vehicle_status: the arming state and, under `auto`, the nav state.
    Status(FieldRef, Option<FieldRef>),
    Landed(FieldRef),
    /// A target velocity, north and east; of trajectory_setpoint (true)
    /// or vehicle_local_position_setpoint.
    TargetVelocity([FieldRef; 2], bool),
    /// The heading, rad.
    Heading(FieldRef),
    RcPwm([FieldRef; 2]),
    Pair([FieldRef; 2]),
    Quaternion([FieldRef; 4]),
    /// A thrust-channel topic ([`super::thrust_topics`]).
    Thrust(super::thrust_topics::ThrustRole),
    /// A topic read whose format lacks a field needed.
    Missing,
}

fn three(l: &Layout, base: &str) -> Option<[FieldRef; 3]> {
    Some([
        l.field(&format!("{base}[0]"))?,
        l.field(&format!("{base}[1]"))?,
        l.field(&format!("{base}[2]"))?,
    ])
}

fn xyz(l: &Layout) -> Option<[FieldRef; 3]> {
    Some([l.field("x")?, l.field("y")?, l.field("z")?])
}

fn pair(l: &Layout, a: &str, b: &str) -> Option<[FieldRef; 2]> {
    Some([l.field(a)?, l.field(b)?])
}

/// ULog data records to events.
#[derive(Debug, Clone)]
pub struct UlogDecoder {
    cfg: DecoderConfig,
    roles: HashMap<u16, Role>,
    /// The IMU topic in use: the most preferred one subscribed so far.
    imu: Option<ImuTopic>,
    accel: Option<[f64; 3]>,
    nav: NavTilt,
    mode: ModeSelect,
    /// trajectory_setpoint is logged: vehicle_local_position_setpoint
    /// (the same targets, written by the position controller) is not read.
    trajectory: bool,
    /// A mode change decoded with a vehicle_status record's armed state,
    /// for the reader to pass on after it ([`Self::take_pending`]).
    pending: Option<Event>,
    /// What was dropped.
    pub counters: DecodeCounters,
}

impl UlogDecoder {
    /// A decoder.
    pub fn new(cfg: DecoderConfig) -> Self {
        Self {
            cfg,
            roles: HashMap::new(),
            imu: None,
            accel: None,
            nav: NavTilt::new(),
            mode: ModeSelect::default(),
            trajectory: false,
            pending: None,
            counters: DecodeCounters::default(),
        }
    }

    fn wanted_imu(&self, t: ImuTopic) -> bool {
        // "auto" and the names of other formats' messages take the preferred one
        match self.cfg.imu {
            ImuSource::SensorCombined => t == ImuTopic::SensorCombined,
            ImuSource::VehicleImu => t == ImuTopic::VehicleImu,
            ImuSource::SensorGyro => t == ImuTopic::SensorGyro,
            _ => true,
        }
    }

    /// Learns what a newly subscribed msg_id carries.
    pub fn subscribed(&mut self, msg_id: u16, sub: &Subscription) {
        let l = &*sub.layout;
        let instance = sub.multi_id == self.cfg.imu_instance;
        let first = sub.multi_id == 0;
        let ch = |c: u8| format!("values[{}]", c.saturating_sub(1));
        let by_mode = self.cfg.reference.by_mode();
        let nav = self.cfg.reference.reads(ReferenceFamily::NavTarget);
        let role = match sub.name.as_str() {
            "sensor_combined" if first => (|| {
                Some(Role::Combined {
                    gyro: three(l, "gyro_rad")?,
                    accel: three(l, "accelerometer_m_s2")?,
                    clipping: l.field("accelerometer_clipping"),
                })
            })()
            .or(Some(Role::Missing)),
            "vehicle_imu" if instance => (|| {
                Some(Role::VehicleImu {
                    angle: three(l, "delta_angle")?,
                    velocity: three(l, "delta_velocity")?,
                    angle_dt: l.field("delta_angle_dt")?,
                    velocity_dt: l.field("delta_velocity_dt")?,
                    sample_t: l.field("timestamp_sample"),
                })
            })()
            .or(Some(Role::Missing)),
            "sensor_gyro" if instance => xyz(l)
                .map(|xyz| Role::Gyro {
                    xyz,
                    sample_t: l.field("timestamp_sample"),
                })
                .or(Some(Role::Missing)),
            "sensor_accel" if instance => xyz(l)
                .map(|xyz| Role::Accel { xyz })
                .or(Some(Role::Missing)),
            "vehicle_status" if first => l
                .field("arming_state")
                .map(|a| Role::Status(a, l.field("nav_state").filter(|_| by_mode)))
                .or(Some(Role::Missing)),
            "trajectory_setpoint" | "vehicle_local_position_setpoint" if first && nav => {
                let trajectory = sub.name == "trajectory_setpoint";
                self.trajectory |= trajectory;
                pair(l, "velocity[0]", "velocity[1]")
                    .or_else(|| pair(l, "vx", "vy"))
                    .map(|v| Role::TargetVelocity(v, trajectory))
                    .or(Some(Role::Missing))
            }
            "vehicle_local_position" if first && nav => l
                .field("heading")
                .or_else(|| l.field("yaw"))
                .map(Role::Heading)
                .or(Some(Role::Missing)),
            "vehicle_land_detected" if first => {
                l.field("landed").map(Role::Landed).or(Some(Role::Missing))
            }
            "input_rc" if first && self.cfg.reference.family() == ReferenceFamily::RcPwm => pair(
                l,
                &ch(self.cfg.rc_roll_channel),
                &ch(self.cfg.rc_pitch_channel),
            )
            .map(Role::RcPwm)
            .or(Some(Role::Missing)),
            "manual_control_setpoint"
                if first && self.cfg.reference.family() == ReferenceFamily::Sticks =>
            {
                pair(l, "roll", "pitch")
                    .or_else(|| pair(l, "y", "x"))
                    .map(Role::Pair)
                    .or(Some(Role::Missing))
            }
            "vehicle_attitude_setpoint"
                if first && self.cfg.reference.family() == ReferenceFamily::Attitude =>
            {
                match (
                    l.field("q_d[0]"),
                    l.field("q_d[1]"),
                    l.field("q_d[2]"),
                    l.field("q_d[3]"),
                ) {
                    (Some(w), Some(x), Some(y), Some(z)) => Some(Role::Quaternion([w, x, y, z])),
                    _ => pair(l, "roll_body", "pitch_body")
                        .map(Role::Pair)
                        .or(Some(Role::Missing)),
                }
            }
            "vehicle_rates_setpoint"
                if first && self.cfg.reference.family() == ReferenceFamily::Rates =>
            {
                pair(l, "roll", "pitch")
                    .map(Role::Pair)
                    .or(Some(Role::Missing))
            }
            _ if first => super::thrust_topics::role(&sub.name, l).map(Role::Thrust),
            _ => None,
        };
        let topic = match &role {
            Some(Role::Combined { .. }) => Some(ImuTopic::SensorCombined),
            Some(Role::VehicleImu { .. }) => Some(ImuTopic::VehicleImu),
            Some(Role::Gyro { .. }) => Some(ImuTopic::SensorGyro),
            _ => None,
        };
        if let Some(t) = topic.filter(|t| self.wanted_imu(*t)) {
            self.imu = Some(self.imu.map_or(t, |cur| cur.min(t)));
        }
        match role {
            Some(r) => self.roles.insert(msg_id, r),
            None => self.roles.remove(&msg_id),
        };
    }

    fn use_imu(&mut self, t: ImuTopic) -> bool {
        let ok = self.imu == Some(t);
        if !ok {
            self.counters.other_imu_source += 1;
        }
        ok
    }

    /// An event the last record carried besides the one it returned (a
    /// mode change with a vehicle_status record).
    pub fn take_pending(&mut self) -> Option<Event> {
        self.pending.take()
    }

    /// The event of one data record, if it is one massest uses.
    pub fn decode(&mut self, msg_id: u16, p: &[u8], t_us: u64) -> Option<Event> {
        let role = *self.roles.get(&msg_id)?;
        match self.event(role, p, t_us) {
            Ok(ev) => ev,
            Err(Missing) => {
                self.counters.missing_fields += 1;
                None
            }
        }
    }

    /// The event of a record of `role`: Ok(None) for one that carries none
    /// (another IMU, an accel record kept for its gyro, a bad RC value),
    /// Err where a field needed is not in it.
    fn event(&mut self, role: Role, p: &[u8], t_us: u64) -> Result<Option<Event>, Missing> {
        let g = |f: &FieldRef| f.get(p).ok_or(Missing);
        let g3 = |f: &[FieldRef; 3]| Ok::<_, Missing>([g(&f[0])?, g(&f[1])?, g(&f[2])?]);
        Ok(match role {
            Role::Combined {
                gyro,
                accel,
                clipping,
            } => {
                if !self.use_imu(ImuTopic::SensorCombined) {
                    return Ok(None);
                }
                Some(Event::Imu(ImuSample {
                    t_us,
                    gyro: g3(&gyro)?,
                    accel: g3(&accel)?,
                    saturated: clipping.and_then(|c| c.get(p)).is_some_and(|c| c != 0.0),
                }))
            }
            Role::VehicleImu {
                angle,
                velocity,
                angle_dt,
                velocity_dt,
                sample_t,
            } => {
                if !self.use_imu(ImuTopic::VehicleImu) {
                    return Ok(None);
                }
                let (da, dv) = (g(&angle_dt)? * 1e-6, g(&velocity_dt)? * 1e-6);
                Some(Event::Imu(ImuSample {
                    t_us: sample_t.and_then(|f| f.get_u64(p)).unwrap_or(t_us),
                    gyro: g3(&angle)?.map(|a| a / da),
                    accel: g3(&velocity)?.map(|v| v / dv),
                    saturated: false,
                }))
            }
            Role::Accel { xyz } => {
                self.accel = Some(g3(&xyz)?);
                None
            }
            Role::Gyro { xyz, sample_t } => {
                if !self.use_imu(ImuTopic::SensorGyro) {
                    return Ok(None);
                }
                // a gyro record before any accel record has no pair yet
                let Some(accel) = self.accel else {
                    return Ok(None);
                };
                Some(Event::Imu(ImuSample {
                    t_us: sample_t.and_then(|f| f.get_u64(p)).unwrap_or(t_us),
                    gyro: g3(&xyz)?,
                    accel,
                    saturated: false,
                }))
            }
            Role::Status(f, nav_state) => {
                // the mode first: the split it makes precedes any sample
                if let Some(n) = nav_state {
                    let m = flight_mode::px4_nav_state(g(&n)? as i64);
                    if self.mode.mode(m).is_some() {
                        self.nav.reset();
                        self.pending = Some(Event::ReferenceMode(m));
                    }
                }
                Some(Event::Armed(g(&f)? == 2.0))
            }
            Role::Heading(h) => {
                self.nav.set_yaw(g(&h)?);
                None
            }
            Role::TargetVelocity(_, false) if self.trajectory => None,
            Role::TargetVelocity([n, e], _) => {
                let v = [g(&n)?, g(&e)?];
                // NaN: a position-only target; no velocity to difference
                let t_s = t_us as f64 * 1e-6;
                let Some((roll, pitch)) = self.nav.target(t_s, TargetQuantity::Velocity, v) else {
                    return Ok(None);
                };
                self.mode
                    .passes(self.cfg.reference.by_mode(), true)
                    .then_some(Event::Reference { roll, pitch })
            }
            Role::Landed(f) => Some(Event::Landed(g(&f)? != 0.0)),
            Role::RcPwm([r, q]) => {
                let (lo, hi) = (f64::from(self.cfg.rc_min_us), f64::from(self.cfg.rc_max_us));
                let (r, q) = (g(&r)?, g(&q)?);
                if r == 0.0 || q == 0.0 || !r.is_finite() || !q.is_finite() {
                    self.counters.bad_reference += 1;
                    return Ok(None);
                }
                if !self.mode.passes(self.cfg.reference.by_mode(), false) {
                    return Ok(None);
                }
                Some(Event::Reference {
                    roll: stick_of_pwm(r, lo, hi),
                    pitch: stick_of_pwm(q, lo, hi),
                })
            }
            Role::Pair([r, q]) => Some(Event::Reference {
                roll: g(&r)?,
                pitch: g(&q)?,
            }),
            Role::Quaternion(q) => {
                let (roll, pitch) =
                    roll_pitch_of_quat([g(&q[0])?, g(&q[1])?, g(&q[2])?, g(&q[3])?]);
                Some(Event::Reference { roll, pitch })
            }
            Role::Thrust(r) => super::thrust_topics::event(&r, p).map_err(|_| Missing)?,
            Role::Missing => return Err(Missing),
        })
    }
}

/// A field needed is not in the record's format (or payload).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Missing;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::logs::ulog::layout::parse_format;
    use crate::settings;
    use std::sync::Arc;

    fn sub(def: &str) -> Subscription {
        let (name, fields) = parse_format(def).unwrap();
        let formats = HashMap::from([(name.clone(), fields)]);
        Subscription {
            layout: Arc::new(Layout::flatten(&name, &formats).unwrap()),
            key: name.clone(),
            name,
            multi_id: 0,
        }
    }

    #[test]
    fn a_topic_lacking_a_needed_field_is_a_counted_miss_not_a_nan() {
        let mut d = UlogDecoder::new(settings::reader(&settings::defaults()).decoder);
        // sensor_combined without its accelerometer, vehicle_status without arming_state
        let imu = sub("sensor_combined:uint64_t timestamp;float[3] gyro_rad;");
        let status = sub("vehicle_status:uint64_t timestamp;uint8_t nav_state;");
        d.subscribed(0, &imu);
        d.subscribed(1, &status);
        assert_eq!(d.decode(0, &[0u8; 20], 5), None);
        assert_eq!(d.decode(1, &[0u8; 9], 5), None);
        assert_eq!(d.counters.missing_fields, 2);
        assert_eq!(d.counters.other_imu_source, 0);
        // the fields in another order than PX4's read by name
        let imu = sub(
            "sensor_combined:float[3] accelerometer_m_s2;uint8_t[4] _padding0;float[3] gyro_rad;uint64_t timestamp;",
        );
        d.subscribed(2, &imu);
        let mut p = Vec::new();
        for v in [0.0f32, 0.0, -9.81] {
            p.extend_from_slice(&v.to_le_bytes());
        }
        p.extend_from_slice(&[0; 4]);
        for v in [0.1f32, 0.2, 0.3] {
            p.extend_from_slice(&v.to_le_bytes());
        }
        p.extend_from_slice(&7u64.to_le_bytes());
        let Some(Event::Imu(s)) = d.decode(2, &p, 7) else {
            panic!("no sample");
        };
        assert!((s.gyro[2] - 0.3).abs() < 1e-7 && (s.accel[2] + 9.81).abs() < 1e-6);
        assert_eq!(d.counters.missing_fields, 2);
    }

    /// GIVEN `auto` WHEN a PX4 log goes from STAB to AUTO_MISSION THEN
    /// input_rc is the reference before, the trajectory_setpoint velocity
    /// after (as the tilt it asks for at the heading), the mode change
    /// passed on after the status record's armed state.
    #[test]
    fn auto_takes_input_rc_in_stab_and_the_trajectory_in_a_mission() {
        let mut cfg = settings::defaults();
        cfg.input.reference_source = crate::config::ReferenceSource::Auto;
        let mut d = UlogDecoder::new(settings::reader(&cfg).decoder);
        let status =
            sub("vehicle_status:uint64_t timestamp;uint8_t arming_state;uint8_t nav_state;");
        let rc = sub("input_rc:uint64_t timestamp;uint16_t[18] values;");
        let pos = sub("vehicle_local_position:uint64_t timestamp;float heading;");
        let traj = sub("trajectory_setpoint:uint64_t timestamp;float[3] velocity;");
        for (i, s) in [&status, &rc, &pos, &traj].into_iter().enumerate() {
            d.subscribed(i as u16, s);
        }
        let st = |nav: u8| {
            let mut p = 0u64.to_le_bytes().to_vec();
            p.extend_from_slice(&[2, nav]);
            p
        };
        let mut rc_p = 0u64.to_le_bytes().to_vec();
        for _ in 0..18 {
            rc_p.extend_from_slice(&1600u16.to_le_bytes());
        }
        let floats = |v: &[f32]| {
            let mut p = 0u64.to_le_bytes().to_vec();
            v.iter().for_each(|x| p.extend_from_slice(&x.to_le_bytes()));
            p
        };
        assert_eq!(d.decode(0, &st(15), 1), Some(Event::Armed(true)));
        assert_eq!(
            d.take_pending(),
            Some(Event::ReferenceMode(flight_mode::ModeReference::Sticks))
        );
        assert!(matches!(
            d.decode(1, &rc_p, 2),
            Some(Event::Reference { .. })
        ));
        assert_eq!(d.decode(0, &st(3), 3), Some(Event::Armed(true)));
        assert_eq!(
            d.take_pending(),
            Some(Event::ReferenceMode(flight_mode::ModeReference::Navigation))
        );
        assert_eq!(d.decode(1, &rc_p, 4), None, "the sticks idle in a mission");
        assert_eq!(d.decode(2, &floats(&[0.0]), 5), None);
        assert_eq!(d.decode(3, &floats(&[0.0, 0.0, 0.0]), 1_000_000), None);
        let Some(Event::Reference { roll, pitch }) =
            d.decode(3, &floats(&[0.1, 0.0, 0.0]), 1_100_000)
        else {
            panic!("no target reference");
        };
        assert!(roll.abs() < 1e-9 && (pitch + (1.0 / crate::units::G0).atan()).abs() < 1e-6);
        assert_eq!(d.counters.missing_fields, 0);
    }
}
