//! ArduPilot messages to the events the gate takes, in SI units on FRD
//! body axes (ArduPilot logs both in that frame):
//!
//! | message | fields | event |
//! | --- | --- | --- |
//! | IMU (instance `I` = `input.imu_instance`; IMU2, IMU3 in logs without `I`) | `GyrX..Z` rad/s, `AccX..Z` m/s^2, `TimeUS` us | IMU sample |
//! | EV | `Id` 10 armed, 11 disarmed, 18 land complete, 28 not landed | armed, landed |
//! | ARM | `ArmState` (1 armed, 0 disarmed) | armed |
//! | RCIN | `C<n>` PWM us of the roll and pitch channels | reference (RC family) |
//! | ATT | `DesRoll`, `DesPitch` deg | reference (attitude family), rad |
//! | MODE | `Mode`, `ModeNum` | counted only: the flight mode does not gate samples |

use super::format::{Column, Format};
use crate::config::ReferenceFamily;
use crate::gate::ImuSample;
use crate::mavlink::decode::{DecodeCounters, DecoderConfig, Event};
use crate::units::stick_of_pwm;

type Field = (usize, Column);

#[derive(Debug, Clone, PartialEq)]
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
                        Some(Role::Imu {
                            gyro: three(f, "Gyr")?,
                            accel: three(f, "Acc")?,
                            instance,
                        })
                    })()
                }
            }
            "EV" => get(f, "Id").map(Role::Event),
            "ARM" => get(f, "ArmState").map(Role::Arm),
            "RCIN" if family == ReferenceFamily::RcPwm => (|| {
                Some(Role::Rc([
                    get(f, &ch(self.cfg.rc_roll_channel))?,
                    get(f, &ch(self.cfg.rc_pitch_channel))?,
                ]))
            })(),
            "ATT" if family == ReferenceFamily::Attitude => {
                (|| Some(Role::Attitude([get(f, "DesRoll")?, get(f, "DesPitch")?])))()
            }
            _ => None,
        };
        self.roles[usize::from(f.type_id)] = role;
    }

    /// The event of one record, if it is one massest uses; `t_us` its TimeUS.
    pub fn decode(&mut self, f: &Format, p: &[u8], t_us: u64) -> Option<Event> {
        let role = self.roles[usize::from(f.type_id)].as_ref()?;
        let v = |(o, c): &Field| p.get(*o..).and_then(|b| c.value(b)).unwrap_or(f64::NAN);
        match role {
            Role::Imu {
                gyro,
                accel,
                instance,
            } => {
                if instance.is_some_and(|i| v(&i) != f64::from(self.cfg.imu_instance)) {
                    self.counters.other_imu_source += 1;
                    return None;
                }
                Some(Event::Imu(ImuSample {
                    t_us,
                    gyro: gyro.map(|g| v(&g)),
                    accel: accel.map(|a| v(&a)),
                    saturated: false,
                }))
            }
            Role::OtherImu => {
                self.counters.other_imu_source += 1;
                None
            }
            Role::Event(id) => match v(id) as i64 {
                10 => Some(Event::Armed(true)),
                11 => Some(Event::Armed(false)),
                18 => Some(Event::Landed(true)),
                28 => Some(Event::Landed(false)),
                _ => None,
            },
            Role::Arm(state) => Some(Event::Armed(v(state) != 0.0)),
            Role::Rc([r, q]) => {
                let (r, q) = (v(r), v(q));
                if r == 0.0 || q == 0.0 || !r.is_finite() || !q.is_finite() {
                    self.counters.bad_reference += 1;
                    return None;
                }
                let (lo, hi) = (f64::from(self.cfg.rc_min_us), f64::from(self.cfg.rc_max_us));
                Some(Event::Reference {
                    roll: stick_of_pwm(r, lo, hi),
                    pitch: stick_of_pwm(q, lo, hi),
                })
            }
            Role::Attitude([r, q]) => Some(Event::Reference {
                roll: v(r).to_radians(),
                pitch: v(q).to_radians(),
            }),
        }
    }
}
