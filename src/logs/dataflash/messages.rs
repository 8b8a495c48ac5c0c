//! ArduPilot messages to the events the gate takes, in SI units on FRD
//! body axes (ArduPilot logs both in that frame):
//!
//! | message | fields | event |
//! | --- | --- | --- |
//! | IMU (instance `I` = `input.imu_instance`; IMU2, IMU3 in logs without `I`) | `GyrX..Z` rad/s, `AccX..Z` m/s^2, `TimeUS` us (`TimeMS` ms in ArduCopter 3.2, 3.3) | IMU sample |
//! | EV | `Id` 10 armed, 15 auto-armed (so armed), 11 disarmed, 18 land complete, 28 not landed (the same ids from 3.2 on) | armed, landed |
//! | ARM | `ArmState` (1 armed, 0 disarmed) | armed |
//! | RCIN | `C<n>` PWM us of the roll and pitch channels | reference (RC family) |
//! | ATT | `DesRoll`, `DesPitch` deg | reference (attitude family), rad |
//! | ATT | `Yaw` deg | the heading that turns a navigation target into body axes |
//! | NTUN (3.x) | `DVelX`, `DVelY` cm/s, north and east target velocity, differenced | reference (navigation-target family), rad |
//! | PSCN, PSCE (4.x) | `TVN`, `TVE` m/s, the same | reference (navigation-target family), rad |
//! | MODE | `Mode` (the mode number) | under `reference_source = "auto"`: which reference ([`crate::flight_mode`]); else counted only |
//! | RCOU, CTUN, BAT, CURR, PARM | see [`super::thrust`] | the thrust channel's inputs |
//!
//! A message massest reads whose format lacks a field it needs (an IMU
//! without `GyrY`, an RCIN without the configured channel, an IMU without
//! a time column) is not a sample: each of its records is counted in
//! [`DecodeCounters::missing_fields`], never turned into a NaN the gate
//! would count as a sensor fault.

use super::format::{Column, Format};
use crate::config::ReferenceFamily;
use crate::flight_mode::{self, ModeSelect};
use crate::gate::ImuSample;
use crate::mavlink::decode::{DecodeCounters, DecoderConfig, Event};
use crate::nav_reference::{NavTilt, TargetQuantity};
use crate::units::stick_of_pwm;

type Field = (usize, Column);

#[derive(Debug, Clone, Copy, PartialEq)]
enum Role {
    Imu {
        gyro: [Field; 3],
        accel: [Field; 3],
        instance: Option<Field>,
    },
    /// An IMU of another instance than the configured one.
    OtherImu,
    Event(Field),
    Arm(Field),
    Rc([Field; 2]),
    /// ATT: the attitude set point (attitude family) and the heading
    /// (navigation-target family), each where read.
    Att {
        des: Option<[Field; 2]>,
        yaw: Option<Field>,
    },
    /// NTUN's target velocity, cm/s north and east.
    NtunVel([Field; 2]),
    /// PSCN's (north, `false`) or PSCE's (east, `true`) target velocity, m/s.
    PscVel(Field, bool),
    /// MODE's mode number (under `auto`).
    Mode(Field),
    /// A thrust-channel message ([`super::thrust`]).
    Thrust(super::thrust::ThrustRole),
    /// A message read whose format lacks a field needed.
    Missing,
}

/// DataFlash records to events.
#[derive(Debug, Clone)]
pub struct DataFlashDecoder {
    cfg: DecoderConfig,
    roles: Vec<Option<Role>>,
    nav: NavTilt,
    /// PSCN's target acceleration north and its time, until its PSCE.
    psc_north: Option<(u64, f64)>,
    mode: ModeSelect,
    /// What was dropped.
    pub counters: DecodeCounters,
}

fn get(f: &Format, a: &str) -> Option<Field> {
    f.field(a)
}

fn three(f: &Format, p: &str) -> Option<[Field; 3]> {
    Some([
        get(f, &format!("{p}X"))?,
        get(f, &format!("{p}Y"))?,
        get(f, &format!("{p}Z"))?,
    ])
}

impl DataFlashDecoder {
    /// A decoder.
    pub fn new(cfg: DecoderConfig) -> Self {
        Self {
            cfg,
            roles: vec![None; 256],
            nav: NavTilt::new(),
            psc_north: None,
            mode: ModeSelect::default(),
            counters: DecodeCounters::default(),
        }
    }

    /// Learns what a newly defined type carries.
    pub fn defined(&mut self, f: &Format) {
        let src = self.cfg.reference;
        let family = src.family();
        let nav = src.reads(ReferenceFamily::NavTarget);
        let inst = self.cfg.imu_instance;
        let ch = |c: u8| format!("C{c}");
        let role = match f.name.as_str() {
            // every imu_source means IMU here: DataFlash has no other IMU message read
            "IMU" | "IMU2" | "IMU3" => {
                let instance = get(f, "I");
                // logs before the I field number instances by name
                let named = match f.name.as_str() {
                    "IMU2" => 1,
                    "IMU3" => 2,
                    _ => 0,
                };
                if instance.is_none() && named != inst {
                    Some(Role::OtherImu)
                } else {
                    (|| {
                        f.time?;
                        Some(Role::Imu {
                            gyro: three(f, "Gyr")?,
                            accel: three(f, "Acc")?,
                            instance,
                        })
                    })()
                    .or(Some(Role::Missing))
                }
            }
            "EV" => get(f, "Id").map(Role::Event).or(Some(Role::Missing)),
            "ARM" => get(f, "ArmState").map(Role::Arm).or(Some(Role::Missing)),
            "RCIN" if family == ReferenceFamily::RcPwm => (|| {
                Some(Role::Rc([
                    get(f, &ch(self.cfg.rc_roll_channel))?,
                    get(f, &ch(self.cfg.rc_pitch_channel))?,
                ]))
            })()
            .or(Some(Role::Missing)),
            "ATT" if family == ReferenceFamily::Attitude || nav => {
                let des = (|| Some([get(f, "DesRoll")?, get(f, "DesPitch")?]))();
                let yaw = get(f, "Yaw");
                match (family == ReferenceFamily::Attitude, des, yaw) {
                    (true, None, _) | (false, _, None) => Some(Role::Missing),
                    (true, des, _) => Some(Role::Att { des, yaw }),
                    (false, _, yaw) => Some(Role::Att { des: None, yaw }),
                }
            }
            "NTUN" if nav => (|| Some(Role::NtunVel([get(f, "DVelX")?, get(f, "DVelY")?])))()
                .or(Some(Role::Missing)),
            "PSCN" if nav => get(f, "TVN")
                .map(|a| Role::PscVel(a, false))
                .or(Some(Role::Missing)),
            "PSCE" if nav => get(f, "TVE")
                .map(|a| Role::PscVel(a, true))
                .or(Some(Role::Missing)),
            "MODE" if src.by_mode() => get(f, "Mode").map(Role::Mode).or(Some(Role::Missing)),
            _ => super::thrust::role(f).map(Role::Thrust),
        };
        self.roles[usize::from(f.type_id)] = role;
    }

    /// The event of one record, if it is one massest uses; `t_us` its own
    /// time (`TimeUS` or `TimeMS`), us since boot, where its format has one.
    pub fn decode(&mut self, f: &Format, p: &[u8], t_us: Option<u64>) -> Option<Event> {
        let role = self.roles[usize::from(f.type_id)]?;
        match self.event(role, p, t_us) {
            Ok(ev) => ev,
            Err(Missing) => {
                self.counters.missing_fields += 1;
                None
            }
        }
    }

    /// The event of a record of `role`: Ok(None) for one that carries none
    /// (another IMU, an EV id not used, a bad RC value, each counted where
    /// it has a counter), Err where a field needed is not in it.
    fn event(&mut self, role: Role, p: &[u8], t_us: Option<u64>) -> Result<Option<Event>, Missing> {
        let v = |f: &Field| value(f, p).ok_or(Missing);
        let by_mode = self.cfg.reference.by_mode();
        Ok(match role {
            Role::Imu {
                gyro,
                accel,
                instance,
            } => {
                if let Some(i) = instance {
                    if v(&i)? != f64::from(self.cfg.imu_instance) {
                        self.counters.other_imu_source += 1;
                        return Ok(None);
                    }
                }
                Some(Event::Imu(ImuSample {
                    t_us: t_us.ok_or(Missing)?,
                    gyro: [v(&gyro[0])?, v(&gyro[1])?, v(&gyro[2])?],
                    accel: [v(&accel[0])?, v(&accel[1])?, v(&accel[2])?],
                    saturated: false,
                }))
            }
            Role::OtherImu => {
                self.counters.other_imu_source += 1;
                None
            }
            Role::Event(id) => match v(&id)? as i64 {
                10 => Some(Event::Armed(true)),
                // AUTO_ARMED: ArduCopter sets it only with the motors armed,
                // so a log opened after its arming (no EV 10, no ARM 1:
                // the 4.5 logs here) is armed from it
                15 => Some(Event::Armed(true)),
                11 => Some(Event::Armed(false)),
                18 => Some(Event::Landed(true)),
                28 => Some(Event::Landed(false)),
                _ => None,
            },
            Role::Arm(state) => Some(Event::Armed(v(&state)? != 0.0)),
            Role::Rc([r, q]) => {
                let (r, q) = (v(&r)?, v(&q)?);
                if !self.mode.passes(by_mode, false) {
                    return Ok(None);
                }
                if r == 0.0 || q == 0.0 || !r.is_finite() || !q.is_finite() {
                    self.counters.bad_reference += 1;
                    return Ok(None);
                }
                let (lo, hi) = (f64::from(self.cfg.rc_min_us), f64::from(self.cfg.rc_max_us));
                Some(Event::Reference {
                    roll: stick_of_pwm(r, lo, hi),
                    pitch: stick_of_pwm(q, lo, hi),
                })
            }
            Role::Att { des, yaw } => {
                if let Some(y) = yaw {
                    self.nav.set_yaw(v(&y)?.to_radians());
                }
                match des {
                    Some([r, q]) => Some(Event::Reference {
                        roll: v(&r)?.to_radians(),
                        pitch: v(&q)?.to_radians(),
                    }),
                    None => None,
                }
            }
            Role::NtunVel([x, y]) => {
                let t = t_us.ok_or(Missing)? as f64 * 1e-6;
                let ne = [v(&x)? * 0.01, v(&y)? * 0.01];
                self.nav_target(t, ne)
            }
            Role::PscVel(a, east) => {
                let (t, a) = (t_us.ok_or(Missing)?, v(&a)?);
                match (east, self.psc_north.take()) {
                    (false, _) => {
                        self.psc_north = Some((t, a));
                        None
                    }
                    // written one after the other, a few us apart
                    (true, Some((tn, n))) if t.abs_diff(tn) < PSC_PAIR_US => {
                        self.nav_target(t as f64 * 1e-6, [n, a])
                    }
                    // a PSCE without its PSCN: no target
                    (true, _) => None,
                }
            }
            Role::Mode(m) => {
                let m = flight_mode::arducopter(v(&m)? as i64);
                let changed = self.mode.mode(m);
                if changed.is_some() {
                    self.nav.reset();
                }
                changed.map(Event::ReferenceMode)
            }
            Role::Thrust(r) => super::thrust::event(&r, p).map_err(|_| Missing)?,
            Role::Missing => return Err(Missing),
        })
    }
}

impl DataFlashDecoder {
    /// A target velocity's tilt reference, where it passes. The target
    /// velocity, not the acceleration logged beside it: differenced, it
    /// gave the smaller sd on the real flights (docs/real-flights.md), and
    /// the logged accelerations are the controller's output (NTUN DAcc) or
    /// a shaped feed-forward that is zero most of a mission (PSCN TAN).
    fn nav_target(&mut self, t_s: f64, ne: [f64; 2]) -> Option<Event> {
        let (roll, pitch) = self.nav.target(t_s, TargetQuantity::Velocity, ne)?;
        self.mode
            .passes(self.cfg.reference.by_mode(), true)
            .then_some(Event::Reference { roll, pitch })
    }
}

/// Most time between a PSCN and its PSCE, us (the logs here: 4 to 30 us;
/// the next pair follows 100 ms later at 10 Hz).
const PSC_PAIR_US: u64 = 20_000;

/// A field needed is not in the record's format (or payload).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Missing;

/// A field's scaled value; None where the payload is short of it.
fn value((o, c): &Field, p: &[u8]) -> Option<f64> {
    p.get(*o..).and_then(|b| c.value(b))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::settings;

    fn decoder() -> DataFlashDecoder {
        DataFlashDecoder::new(settings::reader(&settings::defaults()).decoder)
    }

    fn imu_payload(t_ms: u32) -> Vec<u8> {
        let mut p = t_ms.to_le_bytes().to_vec();
        for v in [0.1f32, 0.2, 0.3, 0.0, 0.0, -9.81] {
            p.extend_from_slice(&v.to_le_bytes());
        }
        p
    }

    #[test]
    fn an_arducopter_3_2_imu_reads_its_time_ms() {
        let f = Format::new(
            2,
            "IMU",
            3 + 28,
            "Iffffff",
            "TimeMS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ",
        )
        .unwrap();
        let mut d = decoder();
        d.defined(&f);
        let p = imu_payload(1500);
        let Some(Event::Imu(s)) = d.decode(&f, &p, f.time_us(&p)) else {
            panic!("no sample");
        };
        assert_eq!(s.t_us, 1_500_000);
        assert!((s.gyro[1] - 0.2).abs() < 1e-7 && (s.accel[2] + 9.81).abs() < 1e-6);
        assert_eq!(d.counters, DecodeCounters::default());
    }

    #[test]
    fn a_message_lacking_a_needed_field_is_a_counted_miss_not_a_nan() {
        // an IMU without AccZ, an IMU without a time column, an EV without Id
        let no_accz = Format::new(
            2,
            "IMU",
            3 + 24,
            "Ifffff",
            "TimeMS,GyrX,GyrY,GyrZ,AccX,AccY",
        )
        .unwrap();
        let no_time =
            Format::new(3, "IMU", 3 + 24, "ffffff", "GyrX,GyrY,GyrZ,AccX,AccY,AccZ").unwrap();
        let ev = Format::new(4, "EV", 4, "B", "Kind").unwrap();
        let mut d = decoder();
        for f in [&no_accz, &no_time, &ev] {
            d.defined(f);
        }
        let p = imu_payload(1500);
        assert_eq!(d.decode(&no_accz, &p[..24], no_accz.time_us(&p)), None);
        assert_eq!(d.decode(&no_time, &p[4..], None), None);
        assert_eq!(d.decode(&ev, &[10], None), None);
        assert_eq!(d.counters.missing_fields, 3);
        // an EV id massest does not use is no miss
        let ev = Format::new(4, "EV", 4, "B", "Id").unwrap();
        d.defined(&ev);
        assert_eq!(d.decode(&ev, &[57], None), None);
        assert_eq!(d.decode(&ev, &[28], None), Some(Event::Landed(false)));
        assert_eq!(d.decode(&ev, &[15], None), Some(Event::Armed(true)));
        assert_eq!(d.counters.missing_fields, 3);
    }

    fn f32s(t_ms: u32, v: &[f32]) -> Vec<u8> {
        let mut p = t_ms.to_le_bytes().to_vec();
        v.iter().for_each(|x| p.extend_from_slice(&x.to_le_bytes()));
        p
    }

    /// GIVEN `auto` WHEN a 3.x log goes from STABILIZE to LOITER THEN the
    /// RCIN is the reference before, the NTUN target velocity after (as
    /// the tilt it asks for, at the ATT heading), with a split between.
    #[test]
    fn auto_takes_the_sticks_in_stabilize_and_the_targets_in_loiter() {
        let mut cfg = settings::defaults();
        cfg.input.reference_source = crate::config::ReferenceSource::Auto;
        let mut d = DataFlashDecoder::new(settings::reader(&cfg).decoder);
        let mode = Format::new(5, "MODE", 3 + 3, "Mh", "Mode,ThrCrs").unwrap();
        let rcin = Format::new(6, "RCIN", 3 + 8, "IHH", "TimeMS,C1,C2").unwrap();
        let att = Format::new(
            7,
            "ATT",
            3 + 20,
            "IccccCCCC",
            "TimeMS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw",
        )
        .unwrap();
        let ntun = Format::new(
            8,
            "NTUN",
            3 + 44,
            "Iffffffffff",
            "TimeMS,DPosX,DPosY,PosX,PosY,DVelX,DVelY,VelX,VelY,DAccX,DAccY",
        )
        .unwrap();
        for f in [&mode, &rcin, &att, &ntun] {
            d.defined(f);
        }
        let mut rc = 1000u32.to_le_bytes().to_vec();
        rc.extend_from_slice(&1600u16.to_le_bytes());
        rc.extend_from_slice(&1500u16.to_le_bytes());
        let ntun_at = |t_ms: u32, vx_cm: f32| {
            f32s(t_ms, &[0.0, 0.0, 0.0, 0.0, vx_cm, 0.0, 0.0, 0.0, 0.0, 0.0])
        };
        // facing north (yaw 0)
        let mut a = 900u32.to_le_bytes().to_vec();
        a.extend_from_slice(&[0u8; 16]);
        d.decode(&att, &a, Some(900_000));
        assert_eq!(
            d.decode(&mode, &[0, 0, 0], None),
            Some(Event::ReferenceMode(flight_mode::ModeReference::Sticks))
        );
        assert!(matches!(
            d.decode(&rcin, &rc, Some(1_000_000)),
            Some(Event::Reference { .. })
        ));
        assert_eq!(d.decode(&ntun, &ntun_at(1000, 0.0), Some(1_000_000)), None);
        assert_eq!(
            d.decode(&mode, &[5, 0, 0], None),
            Some(Event::ReferenceMode(flight_mode::ModeReference::Navigation))
        );
        assert_eq!(
            d.decode(&rcin, &rc, Some(1_100_000)),
            None,
            "sticks idle in loiter"
        );
        assert_eq!(d.decode(&ntun, &ntun_at(1100, 0.0), Some(1_100_000)), None);
        // 0.1 m/s more north in 0.1 s: 1 m/s^2, a pitch nose down
        let Some(Event::Reference { roll, pitch }) =
            d.decode(&ntun, &ntun_at(1200, 10.0), Some(1_200_000))
        else {
            panic!("no target reference");
        };
        assert!(roll.abs() < 1e-9 && (pitch + (1.0 / crate::units::G0).atan()).abs() < 1e-6);
        assert_eq!(
            d.decode(&mode, &[3, 0, 0], None),
            None,
            "LOITER to AUTO: no split"
        );
        assert_eq!(d.counters, DecodeCounters::default());
    }
}
