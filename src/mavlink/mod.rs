//! The MAVLink edge: frame decoding, messages to samples and samples to
//! messages (the tlog file reader is a log reader, [`crate::logs::tlog`]).
//! Nothing below this module sees a MAVLink type.

pub mod decode;
pub mod decode_thrust;
pub mod encode;
pub mod flight_log;
pub mod flight_log_vertical;
pub mod frame;

/// The dialect massest speaks (ArduPilot's, a superset of common).
pub use ::mavlink::dialects::ardupilotmega as dialect;
