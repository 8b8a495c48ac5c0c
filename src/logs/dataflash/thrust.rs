//! ArduPilot messages to the thrust channel's events ([`crate::thrust_inputs`]):
//!
//! | message | fields | event |
//! | --- | --- | --- |
//! | RCOU | `C1..C14` PWM us (`Ch1..Ch12` in 3.3, `Chan1..Chan8` in 3.2) | motor PWMs |
//! | CTUN | `ThO` 0..1 (3.4 on); `ThrOut` 0..1000 (3.2, 3.3); `CRt` climb rate | demand (with the climb rate) |
//! | BAT | `Volt` V, `Curr` A, instance `Inst` / `Instance` 0 | battery |
//! | CURR | `Volt`, `Curr`: V and A as floats (3.4); centivolts and centiamps as integers (3.2, 3.3) | battery |
//! | PARM | `Name`, `Value` | parameter (the thrust curve's, the motor range's, SERVOn_FUNCTION, FRAME_CLASS) |
//!
//! A CTUN without a throttle output (the simulator's `TimeUS,CRt`) gives
//! the climb rate alone.
//!
//! CTUN `CRt` is the inertial navigation's climb rate: an int16 in cm/s
//! in every log here (3.2 `TimeMS,...,DCRt,CRt` `...hh`; 3.4 to 3.6
//! `TimeUS,ThI,...,DCRt,CRt` `...hh`; the FMTU units `n` and multiplier
//! `B`, 0.01, of the later releases), a float in m/s where a release logs
//! it as one.
//!
//! The older logs' throttle output (`ThrOut`, 0..1000) is CTUN's in 3.2 and
//! 3.3 (CURR repeats it); read once, from CTUN.

use super::format::{Column, Format, column, text};
use crate::mavlink::decode::Event;
use crate::thrust_inputs::{
    Battery, BatterySource, Climb, ClimbSource, Demand, DemandSource, MotorOutputs, OutputUnit,
    ThrustParam,
};

type Field = (usize, Column);

/// RCOU channels read.
const RCOU_CHANNELS: usize = 14;
/// No such channel.
const ABSENT: u16 = u16::MAX;

/// What a thrust message's format carries: plain offsets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ThrustRole {
    /// RCOU: the channels' offsets (ABSENT where not logged), one column type.
    Rcou {
        at: [u16; RCOU_CHANNELS],
        column: Column,
        count: u8,
    },
    /// CTUN: the throttle output and its scale to 0..1 (where logged),
    /// the climb rate and its scale to m/s (where logged); at least one.
    Ctun(Option<(Field, f64)>, Option<(Field, f64)>),
    /// BAT or CURR: voltage, current (where logged), their scale to V and
    /// A, the instance (where logged).
    Battery {
        volt: Field,
        curr: Option<Field>,
        scale: f64,
        instance: Option<Field>,
        source: BatterySource,
    },
    /// PARM: name and value.
    Parm(Field, Field),
    /// A thrust message whose format lacks a field needed.
    Missing,
}

/// The role of a newly defined format, if it is a thrust message.
pub fn role(f: &Format) -> Option<ThrustRole> {
    let get = |a: &str| f.field(a);
    let float = column(b'f');
    Some(match f.name.as_str() {
        "RCOU" => rcou(f).unwrap_or(ThrustRole::Missing),
        "CTUN" => {
            // integer column: cm/s (module docs)
            let climb = get("CRt").map(|c| (c, if Some(c.1) == float { 1.0 } else { 0.01 }));
            let demand = match (get("ThO"), get("ThrOut")) {
                (Some(o), _) => Some((o, 1.0)),
                (None, Some(o)) => Some((o, 1e-3)),
                _ => None,
            };
            if demand.is_none() && climb.is_none() {
                ThrustRole::Missing
            } else {
                ThrustRole::Ctun(demand, climb)
            }
        }
        "BAT" | "CURR" => match get("Volt") {
            Some(volt) => ThrustRole::Battery {
                // integer columns: centivolts and centiamps (ArduCopter 3.2, 3.3)
                scale: if Some(volt.1) == float { 1.0 } else { 0.01 },
                volt,
                curr: get("Curr"),
                instance: get("Inst").or_else(|| get("Instance")),
                source: if f.name == "BAT" {
                    BatterySource::Bat
                } else {
                    BatterySource::Curr
                },
            },
            None => ThrustRole::Missing,
        },
        "PARM" => match (get("Name"), get("Value")) {
            (Some(n), Some(v)) => ThrustRole::Parm(n, v),
            _ => ThrustRole::Missing,
        },
        _ => return None,
    })
}

fn rcou(f: &Format) -> Option<ThrustRole> {
    let mut at = [ABSENT; RCOU_CHANNELS];
    let mut column = None;
    let mut count = 0;
    for (c, slot) in at.iter_mut().enumerate() {
        let n = c + 1;
        let field = ["C", "Ch", "Chan"]
            .iter()
            .find_map(|p| f.field(&format!("{p}{n}")));
        if let Some((o, col)) = field {
            *slot = u16::try_from(o).ok()?;
            column.get_or_insert(col);
            count = n as u8;
        }
    }
    Some(ThrustRole::Rcou {
        at,
        column: column?,
        count,
    })
}

/// A field needed is not in the record's format (or payload).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Missing;

fn value((o, c): &Field, p: &[u8]) -> Result<f64, Missing> {
    p.get(*o..).and_then(|b| c.value(b)).ok_or(Missing)
}

/// The event of a record of a thrust message: Ok(None) for one that
/// carries none (another battery instance, a parameter massest does not
/// use), Err where a field needed is not in it.
pub fn event(role: &ThrustRole, p: &[u8]) -> Result<Option<Event>, Missing> {
    Ok(Some(match role {
        ThrustRole::Rcou { at, column, count } => {
            let ch = at[..usize::from(*count)].iter().map(|&o| {
                if o == ABSENT {
                    f32::NAN
                } else {
                    p.get(usize::from(o)..)
                        .and_then(|b| column.value(b))
                        .map_or(f32::NAN, |v| v as f32)
                }
            });
            Event::Motors(MotorOutputs::new(OutputUnit::Pwm, ch))
        }
        ThrustRole::Ctun(demand, climb) => {
            let climb = match climb {
                Some((c, s)) => Some(Climb {
                    m_s: value(c, p)? * s,
                    source: ClimbSource::Ctun,
                }),
                None => None,
            };
            match (demand, climb) {
                (Some((o, scale)), _) => Event::Demand(Demand {
                    value: value(o, p)? * scale,
                    source: DemandSource::Ctun,
                    climb,
                }),
                (None, Some(c)) => Event::Climb(c),
                (None, None) => return Err(Missing),
            }
        }
        ThrustRole::Battery {
            volt,
            curr,
            scale,
            instance,
            source,
        } => {
            if let Some(i) = instance {
                if value(i, p)? != 0.0 {
                    return Ok(None);
                }
            }
            let current = match curr {
                Some(c) => Some(value(c, p)? * scale).filter(|a| *a >= 0.0),
                None => None,
            };
            Event::Battery(Battery {
                voltage_v: Some((value(volt, p)? * scale) as f32),
                current_a: current.map(|a| a as f32),
                source: *source,
            })
        }
        ThrustRole::Parm(n, v) => {
            let name = p.get(n.0..n.0 + n.1.size).ok_or(Missing)?;
            match ThrustParam::of_name(&text(name)) {
                Some(param) => Event::Param(param, value(v, p)?),
                None => return Ok(None),
            }
        }
        ThrustRole::Missing => return Err(Missing),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn old_and_new_formats() {
        // ArduCopter 3.2: Chan1..8 as int16, CURR in centi-units, CTUN ThrOut 0..1000
        let rc = Format::new(
            5,
            "RCOU",
            3 + 20,
            "Ihhhhhhhh",
            "TimeMS,Chan1,Chan2,Chan3,Chan4,Chan5,Chan6,Chan7,Chan8",
        )
        .unwrap();
        let r = role(&rc).unwrap();
        let mut p = 100u32.to_le_bytes().to_vec();
        for v in [1500i16, 1510, 1520, 1530, 0, 0, 0, 0] {
            p.extend_from_slice(&v.to_le_bytes());
        }
        let Ok(Some(Event::Motors(m))) = event(&r, &p) else {
            panic!("no motors")
        };
        assert_eq!(&m.channels()[..4], &[1500.0, 1510.0, 1520.0, 1530.0]);
        assert_eq!(m.count, 8);
        let curr = Format::new(
            6,
            "CURR",
            3 + 20,
            "IhIhhhf",
            "TimeMS,ThrOut,ThrInt,Volt,Curr,Vcc,CurrTot",
        )
        .unwrap();
        let mut p = 100u32.to_le_bytes().to_vec();
        p.extend_from_slice(&400i16.to_le_bytes());
        p.extend_from_slice(&0u32.to_le_bytes());
        for v in [1185i16, 1234, 500] {
            p.extend_from_slice(&v.to_le_bytes());
        }
        p.extend_from_slice(&0f32.to_le_bytes());
        let Ok(Some(Event::Battery(b))) = event(&role(&curr).unwrap(), &p) else {
            panic!("no battery")
        };
        assert!((b.voltage_v.unwrap() - 11.85).abs() < 1e-5);
        assert!((b.current_a.unwrap() - 12.34).abs() < 1e-5);
        let ctun =
            Format::new(7, "CTUN", 3 + 12, "Ihhhh", "TimeMS,ThrIn,AngBst,ThrOut,CRt").unwrap();
        let mut p = 100u32.to_le_bytes().to_vec();
        for v in [400i16, 0, 450, -125] {
            p.extend_from_slice(&v.to_le_bytes());
        }
        let Ok(Some(Event::Demand(d))) = event(&role(&ctun).unwrap(), &p) else {
            panic!("no demand")
        };
        assert!((d.value - 0.45).abs() < 1e-12);
        // CRt as an int16: cm/s
        let c = d.climb.unwrap();
        assert!((c.m_s + 1.25).abs() < 1e-12 && c.source == ClimbSource::Ctun);
        // PARM with a name massest uses, and one it does not
        let parm = Format::new(8, "PARM", 3 + 28, "QNf", "TimeUS,Name,Value").unwrap();
        let r = role(&parm).unwrap();
        let rec = |name: &str, v: f32| {
            let mut p = 0u64.to_le_bytes().to_vec();
            let mut n = name.as_bytes().to_vec();
            n.resize(16, 0);
            p.extend(n);
            p.extend_from_slice(&v.to_le_bytes());
            p
        };
        assert_eq!(
            event(&r, &rec("SERVO5_FUNCTION", 33.0)),
            Ok(Some(Event::Param(ThrustParam::ServoFunction(5), 33.0)))
        );
        assert_eq!(event(&r, &rec("MOT_THST_HOVER", 0.3)), Ok(None));
        // a BAT without Volt is a miss
        let bat = Format::new(9, "BAT", 3 + 12, "QBf", "TimeUS,Inst,Curr").unwrap();
        assert_eq!(role(&bat), Some(ThrustRole::Missing));
    }
}
