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
//! | MODE | `Mode`, `ModeNum` | counted only: the flight mode does not gate samples |
//! | RCOU, CTUN, BAT, CURR, PARM | see [`super::thrust`] | the thrust channel's inputs |
//!
//! A message massest reads whose format lacks a field it needs (an IMU
//! without `GyrY`, an RCIN without the configured channel, an IMU without
//! a time column) is not a sample: each of its records is counted in
//! [`DecodeCounters::missing_fields`], never turned into a NaN the gate
//! would count as a sensor fault.

use super::format::{Column, Format};
use crate::config::ReferenceFamily;
use crate::gate::ImuSample;
use crate::mavlink::decode::{DecodeCounters, DecoderConfig, Event};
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
    Attitude([Field; 2]),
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
            counters: DecodeCounters::default(),
        }
    }

    /// Learns what a newly defined type carries.
    pub fn defined(&mut self, f: &Format) {
        let family = self.cfg.reference.family();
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
            "ATT" if family == ReferenceFamily::Attitude => {
                (|| Some(Role::Attitude([get(f, "DesRoll")?, get(f, "DesPitch")?])))()
                    .or(Some(Role::Missing))
            }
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
            Role::Attitude([r, q]) => Some(Event::Reference {
                roll: v(&r)?.to_radians(),
                pitch: v(&q)?.to_radians(),
            }),
            Role::Thrust(r) => super::thrust::event(&r, p).map_err(|_| Missing)?,
            Role::Missing => return Err(Missing),
        })
    }
}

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
}
