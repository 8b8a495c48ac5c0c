//! PX4 topics to the thrust channel's events ([`crate::thrust_inputs`]),
//! each topic's first instance:
//!
//! | topic | fields | event |
//! | --- | --- | --- |
//! | actuator_motors (v1.13 on) | `control[0..]` 0..1 per motor, NaN unused | motor fractions |
//! | actuator_outputs | `output[0..noutputs]` PWM us | motor PWMs |
//! | actuator_controls_0 (before v1.14) | `control[3]` 0..1 | demand |
//! | vehicle_thrust_setpoint (v1.13 on) | `xyz[2]`, negative up | demand `-xyz[2]` |
//! | battery_status | `voltage_v` (else `voltage_filtered_v`) V, `current_a` A (-1 unknown) | battery |
//! | hover_thrust_estimate | `hover_thrust` where `valid` | hover thrust (a cross-check) |
//! | vehicle_local_position | `vz` m/s (NED: down positive) where `v_z_valid` | climb rate `-vz` |
//! | the header's parameters | PWM_MAIN_MIN/MAX, THR_MDL_FAC, CA_ROTOR_COUNT, MAV_TYPE | parameter |
//!
//! `actuator_motors.control` is 0..1 for the motors of a multirotor in
//! every PX4 release that logs it (-1..0 only for reversible motors, which
//! a multirotor's are not): it is read as fractions as it stands.

use super::layout::{FieldRef, Layout};
use crate::mavlink::decode::Event;
use crate::thrust_inputs::{
    Battery, BatterySource, Climb, ClimbSource, Demand, DemandSource, MAX_CHANNELS, MotorOutputs,
    OutputUnit, ThrustParam,
};

/// What a thrust topic's format carries: plain offsets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ThrustRole {
    /// An array of outputs: its first element, its length, the count field
    /// (where logged), the unit.
    Outputs {
        first: FieldRef,
        len: u8,
        count: Option<FieldRef>,
        unit: OutputUnit,
    },
    /// A demand field, its sign and source.
    Demand(FieldRef, f64, DemandSource),
    /// battery_status: voltage, current.
    Battery(FieldRef, Option<FieldRef>),
    /// hover_thrust_estimate: the estimate, its validity.
    HoverThrust(FieldRef, Option<FieldRef>),
    /// vehicle_local_position: `vz` (down positive), its validity.
    Climb(FieldRef, Option<FieldRef>),
    /// A thrust topic whose format lacks a field needed.
    Missing,
}

/// The length of array `base` in a layout (`base[0]`, `base[1]`, ...).
fn array(l: &Layout, base: &str) -> Option<(FieldRef, u8)> {
    let first = l.field(&format!("{base}[0]"))?;
    let len = (1..MAX_CHANNELS)
        .take_while(|i| l.field(&format!("{base}[{i}]")).is_some())
        .count()
        + 1;
    Some((first, len as u8))
}

/// The role of a subscribed topic's first instance, if it is a thrust topic.
pub fn role(name: &str, l: &Layout) -> Option<ThrustRole> {
    let outputs = |base: &str, count: Option<FieldRef>, unit| {
        array(l, base).map(|(first, len)| ThrustRole::Outputs {
            first,
            len,
            count,
            unit,
        })
    };
    let role = match name {
        "actuator_motors" => outputs("control", None, OutputUnit::Fraction),
        "actuator_outputs" => outputs("output", l.field("noutputs"), OutputUnit::Pwm),
        "actuator_controls_0" => l
            .field("control[3]")
            .map(|f| ThrustRole::Demand(f, 1.0, DemandSource::ActuatorControls)),
        "vehicle_thrust_setpoint" => l
            .field("xyz[2]")
            .map(|f| ThrustRole::Demand(f, -1.0, DemandSource::ThrustSetpoint)),
        "battery_status" => l
            .field("voltage_v")
            .or_else(|| l.field("voltage_filtered_v"))
            .map(|v| ThrustRole::Battery(v, l.field("current_a"))),
        "hover_thrust_estimate" => l
            .field("hover_thrust")
            .map(|h| ThrustRole::HoverThrust(h, l.field("valid"))),
        "vehicle_local_position" => l
            .field("vz")
            .map(|v| ThrustRole::Climb(v, l.field("v_z_valid"))),
        _ => return None,
    };
    Some(role.unwrap_or(ThrustRole::Missing))
}

/// A field needed is not in the record's payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Missing;

/// The event of a record of a thrust topic: Ok(None) for one that carries
/// none (an invalid hover estimate), Err where a field needed is short.
pub fn event(role: &ThrustRole, p: &[u8]) -> Result<Option<Event>, Missing> {
    let g = |f: &FieldRef| f.get(p).ok_or(Missing);
    Ok(Some(match *role {
        ThrustRole::Outputs {
            first,
            len,
            count,
            unit,
        } => {
            let n = match count {
                Some(c) => (g(&c)?.max(0.0) as usize).min(usize::from(len)),
                None => usize::from(len),
            };
            let size = first.ty.size();
            let mut ch = [f32::NAN; MAX_CHANNELS];
            for (i, slot) in ch.iter_mut().enumerate().take(n) {
                let f = FieldRef {
                    offset: first.offset + i * size,
                    ..first
                };
                *slot = g(&f)? as f32;
            }
            Event::Motors(MotorOutputs::new(unit, ch.into_iter().take(n)))
        }
        ThrustRole::Demand(f, sign, source) => Event::Demand(Demand {
            value: sign * g(&f)?,
            source,
            climb: None,
        }),
        ThrustRole::Battery(v, c) => Event::Battery(Battery {
            voltage_v: Some(g(&v)? as f32),
            current_a: c
                .map(|c| g(&c))
                .transpose()?
                .filter(|a| *a >= 0.0)
                .map(|a| a as f32),
            source: BatterySource::BatteryStatusTopic,
        }),
        ThrustRole::HoverThrust(h, valid) => {
            if valid.map(|v| g(&v)).transpose()? == Some(0.0) {
                return Ok(None);
            }
            Event::HoverThrust(g(&h)?)
        }
        ThrustRole::Climb(v, valid) => {
            if valid.map(|v| g(&v)).transpose()? == Some(0.0) {
                return Ok(None);
            }
            Event::Climb(Climb {
                m_s: -g(&v)?,
                source: ClimbSource::VehicleLocalPosition,
            })
        }
        ThrustRole::Missing => return Err(Missing),
    }))
}

/// The event of a header parameter, if it is one of the thrust channel's.
pub fn parameter(name: &str, value: f64) -> Option<Event> {
    ThrustParam::of_name(name).map(|p| Event::Param(p, value))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::logs::ulog::layout::parse_format;
    use std::collections::HashMap;

    fn layout(def: &str) -> Layout {
        let (name, fields) = parse_format(def).unwrap();
        Layout::flatten(&name, &HashMap::from([(name.clone(), fields)])).unwrap()
    }

    #[test]
    fn outputs_setpoint_and_battery() {
        let l = layout("actuator_outputs:uint64_t timestamp;uint32_t noutputs;float[16] output;");
        let r = role("actuator_outputs", &l).unwrap();
        let mut p = 5u64.to_le_bytes().to_vec();
        p.extend_from_slice(&4u32.to_le_bytes());
        for k in 0..16 {
            p.extend_from_slice(&(1100.0f32 + k as f32).to_le_bytes());
        }
        let Ok(Some(Event::Motors(m))) = event(&r, &p) else {
            panic!("no outputs")
        };
        assert_eq!(m.channels(), &[1100.0, 1101.0, 1102.0, 1103.0]);
        let l = layout("vehicle_thrust_setpoint:uint64_t timestamp;float[3] xyz;");
        let mut p = 5u64.to_le_bytes().to_vec();
        for v in [0.0f32, 0.0, -0.6] {
            p.extend_from_slice(&v.to_le_bytes());
        }
        let Ok(Some(Event::Demand(d))) = event(&role("vehicle_thrust_setpoint", &l).unwrap(), &p)
        else {
            panic!("no demand")
        };
        assert!((d.value - 0.6).abs() < 1e-6);
        let l =
            layout("battery_status:uint64_t timestamp;float voltage_filtered_v;float current_a;");
        let mut p = 5u64.to_le_bytes().to_vec();
        for v in [15.5f32, -1.0] {
            p.extend_from_slice(&v.to_le_bytes());
        }
        let Ok(Some(Event::Battery(b))) = event(&role("battery_status", &l).unwrap(), &p) else {
            panic!("no battery")
        };
        assert_eq!((b.voltage_v, b.current_a), (Some(15.5), None));
        let l = layout("vehicle_local_position:uint64_t timestamp;float vz;bool v_z_valid;");
        let mut p = 5u64.to_le_bytes().to_vec();
        p.extend_from_slice(&0.5f32.to_le_bytes());
        p.push(1);
        let Ok(Some(Event::Climb(c))) = event(&role("vehicle_local_position", &l).unwrap(), &p)
        else {
            panic!("no climb")
        };
        assert_eq!((c.m_s, c.source), (-0.5, ClimbSource::VehicleLocalPosition));
        *p.last_mut().unwrap() = 0;
        assert_eq!(
            event(&role("vehicle_local_position", &l).unwrap(), &p),
            Ok(None)
        );
        let l = layout("battery_status:uint64_t timestamp;float current_a;");
        assert_eq!(role("battery_status", &l), Some(ThrustRole::Missing));
    }
}
