//! MAVLink messages to the thrust channel's events ([`crate::thrust_inputs`]):
//!
//! | message | fields | event |
//! | --- | --- | --- |
//! | SERVO_OUTPUT_RAW (port 0) | `servo1_raw..servo8_raw` PWM us | motor PWMs |
//! | ACTUATOR_OUTPUT_STATUS | `actuator[i]` of the `active` bits, PWM us | motor PWMs |
//! | ATTITUDE_TARGET | `thrust` 0..1 | demand |
//! | VFR_HUD | `throttle` %, `climb` m/s | demand (with the climb rate) |
//! | LOCAL_POSITION_NED | `vz` m/s, down positive | climb rate `-vz` |
//! | SYS_STATUS | `voltage_battery` mV (65535 unknown), `current_battery` cA (-1 unknown) | battery |
//! | BATTERY_STATUS (id 0) | `voltages[]` mV per cell (65535 unused), `current_battery` cA | battery |
//! | PARAM_VALUE | `param_id`, `param_value` | parameter |
//! | HEARTBEAT (an autopilot's) | `type` (MAV_TYPE: quad, hexa, octo) | parameter (vehicle type) |
//!
//! These run beside [`super::decode::Decoder::decode`] on the vehicle's
//! messages only (the caller checks the system), so that a message that is
//! also a reference (ATTITUDE_TARGET) or the armed state (HEARTBEAT) gives
//! both events.

use super::decode::Event;
use super::dialect::{MavAutopilot, MavMessage, SERVO_OUTPUT_RAW_DATA};
use crate::thrust_inputs::{
    Battery, BatterySource, Climb, ClimbSource, Demand, DemandSource, MotorOutputs, OutputUnit,
    ThrustParam,
};

/// The thrust channel's event of one of the vehicle's messages, if any.
pub fn thrust_event(msg: &MavMessage) -> Option<Event> {
    Some(match msg {
        MavMessage::SERVO_OUTPUT_RAW(s) if s.port == 0 => Event::Motors(MotorOutputs::new(
            OutputUnit::Pwm,
            servo_channels(s).map(f32::from),
        )),
        MavMessage::ACTUATOR_OUTPUT_STATUS(a) => {
            let n = 32 - a.active.leading_zeros() as usize;
            Event::Motors(MotorOutputs::new(
                OutputUnit::Pwm,
                a.actuator.iter().take(n).copied(),
            ))
        }
        MavMessage::ATTITUDE_TARGET(a) => Event::Demand(Demand {
            value: f64::from(a.thrust),
            source: DemandSource::AttitudeTarget,
            climb: None,
        }),
        MavMessage::VFR_HUD(v) => Event::Demand(Demand {
            value: f64::from(v.throttle) / 100.0,
            source: DemandSource::VfrHud,
            climb: Some(Climb {
                m_s: f64::from(v.climb),
                source: ClimbSource::VfrHud,
            }),
        }),
        MavMessage::LOCAL_POSITION_NED(p) => Event::Climb(Climb {
            m_s: -f64::from(p.vz),
            source: ClimbSource::LocalPositionNed,
        }),
        MavMessage::SYS_STATUS(s) => Event::Battery(Battery {
            voltage_v: millivolts(s.voltage_battery),
            current_a: centiamps(s.current_battery),
            source: BatterySource::SysStatus,
        }),
        MavMessage::BATTERY_STATUS(b) if b.id == 0 => {
            let cells = b.voltages.iter().take_while(|v| **v != u16::MAX);
            let mv: u32 = cells.clone().map(|v| u32::from(*v)).sum();
            Event::Battery(Battery {
                voltage_v: (cells.count() > 0 && mv > 0).then(|| mv as f32 / 1000.0),
                current_a: centiamps(b.current_battery),
                source: BatterySource::BatteryStatus,
            })
        }
        MavMessage::PARAM_VALUE(p) => {
            let name = p.param_id.to_str().ok()?.trim_end_matches('\0');
            Event::Param(ThrustParam::of_name(name)?, f64::from(p.param_value))
        }
        MavMessage::HEARTBEAT(h) if h.autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID => {
            Event::Param(ThrustParam::VehicleType, f64::from(h.mavtype as u32))
        }
        _ => return None,
    })
}

/// The eight PWMs of a SERVO_OUTPUT_RAW, servo 1 first, us.
pub fn servo_channels(s: &SERVO_OUTPUT_RAW_DATA) -> [u16; 8] {
    [
        s.servo1_raw,
        s.servo2_raw,
        s.servo3_raw,
        s.servo4_raw,
        s.servo5_raw,
        s.servo6_raw,
        s.servo7_raw,
        s.servo8_raw,
    ]
}

/// A voltage in mV, None for 65535 (unknown) and 0.
fn millivolts(mv: u16) -> Option<f32> {
    (mv != u16::MAX && mv != 0).then(|| f32::from(mv) / 1000.0)
}

/// A current in cA, None for -1 (unknown).
fn centiamps(ca: i16) -> Option<f32> {
    (ca >= 0).then(|| f32::from(ca) / 100.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mavlink::dialect::{
        BATTERY_STATUS_DATA, HEARTBEAT_DATA, LOCAL_POSITION_NED_DATA, MavType, PARAM_VALUE_DATA,
        SYS_STATUS_DATA, VFR_HUD_DATA,
    };

    #[test]
    fn units_and_unknowns() {
        let Some(Event::Motors(m)) =
            thrust_event(&MavMessage::SERVO_OUTPUT_RAW(SERVO_OUTPUT_RAW_DATA {
                servo1_raw: 1500,
                servo4_raw: 1100,
                ..Default::default()
            }))
        else {
            panic!("no motors")
        };
        assert_eq!((m.count, m.values[0], m.values[3]), (8, 1500.0, 1100.0));
        let sys = |mv, ca| {
            thrust_event(&MavMessage::SYS_STATUS(SYS_STATUS_DATA {
                voltage_battery: mv,
                current_battery: ca,
                ..Default::default()
            }))
        };
        let Some(Event::Battery(b)) = sys(16_200, 1234) else {
            panic!()
        };
        assert_eq!((b.voltage_v, b.current_a), (Some(16.2), Some(12.34)));
        let Some(Event::Battery(b)) = sys(u16::MAX, -1) else {
            panic!()
        };
        assert_eq!((b.voltage_v, b.current_a), (None, None));
        let mut voltages = [u16::MAX; 10];
        voltages[..4].copy_from_slice(&[4000, 4000, 4000, 4100]);
        let Some(Event::Battery(b)) =
            thrust_event(&MavMessage::BATTERY_STATUS(BATTERY_STATUS_DATA {
                voltages,
                current_battery: -1,
                ..Default::default()
            }))
        else {
            panic!()
        };
        assert_eq!((b.voltage_v, b.current_a), (Some(16.1), None));
        assert_eq!(
            thrust_event(&MavMessage::VFR_HUD(VFR_HUD_DATA {
                throttle: 45,
                climb: 1.5,
                ..Default::default()
            })),
            Some(Event::Demand(Demand {
                value: 0.45,
                source: DemandSource::VfrHud,
                climb: Some(Climb {
                    m_s: 1.5,
                    source: ClimbSource::VfrHud
                }),
            }))
        );
        assert_eq!(
            thrust_event(&MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                vz: 0.75,
                ..Default::default()
            })),
            Some(Event::Climb(Climb {
                m_s: -0.75,
                source: ClimbSource::LocalPositionNed
            }))
        );
        assert_eq!(
            thrust_event(&MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
                param_id: "MOT_SPIN_MIN".into(),
                param_value: 0.12,
                ..Default::default()
            })),
            Some(Event::Param(ThrustParam::SpinMin, f64::from(0.12f32)))
        );
        assert_eq!(
            thrust_event(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                mavtype: MavType::MAV_TYPE_OCTOROTOR,
                autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
                ..Default::default()
            })),
            Some(Event::Param(ThrustParam::VehicleType, 14.0))
        );
    }
}
