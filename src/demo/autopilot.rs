//! The autopilot's side of the simulated vehicle's link: what an
//! ArduCopter does with a companion's requests. SET_MESSAGE_INTERVAL is
//! acknowledged and kept (the flight's messages then go out at that rate:
//! [`Pacer`]); PARAM_REQUEST_READ of a parameter the vehicle has is
//! answered with PARAM_VALUE ([`param_value`]), of one it has not with
//! nothing, as ArduPilot does. Without it the daemon would see the motor
//! outputs at the log's 50 Hz instead of the 25 Hz it asks for, and its
//! CPU would be measured on the wrong load.

use crate::mavlink::dialect::{
    COMMAND_ACK_DATA, MavCmd, MavMessage, MavParamType, MavResult, PARAM_VALUE_DATA,
};
use crate::mavlink::flight_log_vertical::param_value;
use crate::thrust_curve::ThrustCurve;
use ::mavlink::Message;
use std::collections::HashMap;
use std::sync::Mutex;

/// How many parameters the simulated vehicle says it has (PARAM_VALUE's
/// `param_count`; a real ArduCopter has about 1,000).
const PARAM_COUNT: u16 = 1000;

/// The simulated autopilot's state: the stream intervals asked for.
#[derive(Debug)]
pub struct Autopilot {
    curve: ThrustCurve,
    motors: u8,
    /// Message id to interval, us.
    intervals: Mutex<HashMap<u32, u64>>,
}

impl Autopilot {
    /// An ArduCopter reporting `curve`, `motors` motors on servos 1 to `motors`.
    pub fn new(curve: ThrustCurve, motors: u8) -> Self {
        Self {
            curve,
            motors,
            intervals: Mutex::new(HashMap::new()),
        }
    }

    /// The answers to `msg` (sent to the vehicle): a COMMAND_ACK of a
    /// SET_MESSAGE_INTERVAL (the interval kept; 0 or negative restores the
    /// log's rate), a PARAM_VALUE of a PARAM_REQUEST_READ by name.
    pub fn answer(&self, msg: &MavMessage) -> Option<MavMessage> {
        match msg {
            MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => {
                let (id, us) = (c.param1 as u32, c.param2);
                if let Ok(mut m) = self.intervals.lock() {
                    if us > 0.0 && us.is_finite() {
                        m.insert(id, us.round() as u64);
                    } else {
                        m.remove(&id);
                    }
                }
                Some(MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                    command: c.command,
                    result: MavResult::MAV_RESULT_ACCEPTED,
                }))
            }
            MavMessage::PARAM_REQUEST_READ(r) => {
                let name = r.param_id.to_str().ok()?;
                let value = param_value(&self.curve, self.motors, name)?;
                Some(MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
                    param_value: value,
                    param_count: PARAM_COUNT,
                    param_index: u16::MAX,
                    param_id: name.into(),
                    param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
                }))
            }
            _ => None,
        }
    }

    /// The interval asked for message `id`, us.
    fn interval_us(&self, id: u32) -> Option<u64> {
        self.intervals.lock().ok()?.get(&id).copied()
    }
}

/// Decimates a flight's messages to the intervals asked for: a message
/// whose interval is longer than the log's period goes out on the
/// interval's grid (a 50 Hz stream asked at 25 Hz: every other one); one
/// asked faster than the log has it goes out at the log's rate.
/// Unsolicited PARAM_VALUEs (a log's parameter download) are left out: over
/// a link the vehicle answers requests instead.
#[derive(Debug, Default)]
pub struct Pacer {
    next_us: HashMap<u32, u64>,
}

impl Pacer {
    /// Whether `msg`, due at `t_us` of the flight, goes out.
    pub fn keep(&mut self, autopilot: &Autopilot, t_us: u64, msg: &MavMessage) -> bool {
        if matches!(msg, MavMessage::PARAM_VALUE(_)) {
            return false;
        }
        let id = msg.message_id();
        let Some(interval) = autopilot.interval_us(id) else {
            return true;
        };
        let next = self.next_us.entry(id).or_insert(t_us);
        if t_us < *next {
            return false;
        }
        // on the grid, unless a gap left it behind
        *next = if *next + interval > t_us {
            *next + interval
        } else {
            t_us + interval
        };
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::thrust_streams;
    use crate::mavlink::dialect::{SERVO_OUTPUT_RAW_DATA, SYS_STATUS_DATA};
    use crate::mavlink::encode::set_message_interval;
    use ::mavlink::MessageData;

    #[test]
    fn the_requested_rates_are_kept_and_the_parameters_answered() {
        let ap = Autopilot::new(ThrustCurve::ARDUPILOT_DEFAULT, 4);
        let servo = MavMessage::SERVO_OUTPUT_RAW(SERVO_OUTPUT_RAW_DATA::default());
        let mut pacer = Pacer::default();
        // before a request: the log's rate
        assert!((0..4).all(|k| pacer.keep(&ap, k * 20_000, &servo)));
        let req = set_message_interval((1, 1), SERVO_OUTPUT_RAW_DATA::ID, 1e6 / 25.0);
        assert!(
            matches!(ap.answer(&req), Some(MavMessage::COMMAND_ACK(a)) if a.result == MavResult::MAV_RESULT_ACCEPTED)
        );
        let mut pacer = Pacer::default();
        let kept = (0..50)
            .filter(|k| pacer.keep(&ap, k * 20_000, &servo))
            .count();
        assert_eq!(kept, 25, "50 Hz asked at 25 Hz over 1 s");
        // other messages untouched
        let sys = MavMessage::SYS_STATUS(SYS_STATUS_DATA::default());
        assert!((0..10).all(|k| pacer.keep(&ap, k * 100_000, &sys)));

        let mut answered = 0;
        for r in thrust_streams::param_requests((1, 1)) {
            let MavMessage::PARAM_REQUEST_READ(q) = &r else {
                panic!()
            };
            let name = q.param_id.to_str().unwrap().to_string();
            match ap.answer(&r) {
                Some(MavMessage::PARAM_VALUE(v)) => {
                    answered += 1;
                    assert_eq!(v.param_id.to_str().unwrap(), name);
                    match name.as_str() {
                        "MOT_THST_EXPO" => assert_eq!(v.param_value, 0.65),
                        "SERVO3_FUNCTION" => assert_eq!(v.param_value, 35.0),
                        "SERVO5_FUNCTION" => assert_eq!(v.param_value, 0.0),
                        _ => {}
                    }
                }
                None => assert!(
                    name.starts_with("PWM_MAIN") || name == "THR_MDL_FAC",
                    "{name}"
                ),
                Some(other) => panic!("{other:?}"),
            }
        }
        assert_eq!(
            answered, 16,
            "ArduCopter's 8 curve parameters and 8 servo functions"
        );
    }
}
