//! What the daemon asks the autopilot for the thrust channel, beside the
//! IMU and RC streams: the motor outputs and the battery at modest rates
//! (SET_MESSAGE_INTERVAL), and, once per request round, the parameters
//! that say how a command becomes thrust and which outputs are motors
//! (PARAM_REQUEST_READ by name; the autopilot answers with PARAM_VALUE,
//! which the ingest reads). ArduPilot streams SERVO_OUTPUT_RAW, PX4
//! ACTUATOR_OUTPUT_STATUS: each is asked of the autopilot that sends it.
//! LOCAL_POSITION_NED carries the navigation filter's climb rate (`-vz`),
//! the thrust channel's inflow regressor, on both.

use crate::mavlink::dialect::{
    ACTUATOR_OUTPUT_STATUS_DATA, BATTERY_STATUS_DATA, LOCAL_POSITION_NED_DATA, MavMessage,
    PARAM_REQUEST_READ_DATA, SERVO_OUTPUT_RAW_DATA, SYS_STATUS_DATA,
};
use crate::thrust_inputs::ThrustParam;
use ::mavlink::MessageData;

/// Motor outputs' rate asked for, Hz: a command held at the IMU samples
/// goes stale after 0.5 s ([`crate::vertical_hold::STALE_S`]).
pub const MOTOR_STREAM_HZ: f64 = 25.0;
/// Battery messages' rate asked for, Hz (held for 2 s).
pub const BATTERY_STREAM_HZ: f64 = 5.0;

/// The climb rate's rate asked for, Hz: held for 0.5 s
/// ([`crate::vertical_hold::CLIMB_STALE_S`]), so at least a few per block.
pub const CLIMB_STREAM_HZ: f64 = 10.0;

/// The thrust channel's streams, (message id, Hz), for an autopilot that
/// is PX4 or not.
pub fn streams(px4: bool) -> [(u32, f64); 4] {
    let motors = if px4 {
        ACTUATOR_OUTPUT_STATUS_DATA::ID
    } else {
        SERVO_OUTPUT_RAW_DATA::ID
    };
    [
        (motors, MOTOR_STREAM_HZ),
        (SYS_STATUS_DATA::ID, BATTERY_STREAM_HZ),
        (BATTERY_STATUS_DATA::ID, BATTERY_STREAM_HZ),
        (LOCAL_POSITION_NED_DATA::ID, CLIMB_STREAM_HZ),
    ]
}

/// The parameter reads: the curve's ([`ThrustParam::REQUESTED`]) and the
/// first eight SERVOn_FUNCTION (which outputs are motors).
pub fn param_requests(target: (u8, u8)) -> impl Iterator<Item = MavMessage> {
    let servos = (1..=8).map(|n| format!("SERVO{n}_FUNCTION"));
    ThrustParam::REQUESTED
        .into_iter()
        .map(str::to_string)
        .chain(servos)
        .map(move |name| {
            MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
                // -1: by name
                param_index: -1,
                target_system: target.0,
                target_component: target.1,
                param_id: name.as_str().into(),
            })
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_requested_parameter_is_one_the_ingest_reads() {
        let reqs: Vec<_> = param_requests((1, 1)).collect();
        assert_eq!(reqs.len(), ThrustParam::REQUESTED.len() + 8);
        for m in reqs {
            let MavMessage::PARAM_REQUEST_READ(r) = m else {
                panic!()
            };
            assert_eq!(
                (r.target_system, r.target_component, r.param_index),
                (1, 1, -1)
            );
            let name = r.param_id.to_str().unwrap();
            assert!(ThrustParam::of_name(name).is_some(), "{name}");
        }
        assert_eq!(streams(false)[0].0, SERVO_OUTPUT_RAW_DATA::ID);
        assert_eq!(streams(true)[0].0, ACTUATOR_OUTPUT_STATUS_DATA::ID);
        assert!(streams(true).contains(&(LOCAL_POSITION_NED_DATA::ID, CLIMB_STREAM_HZ)));
    }
}
