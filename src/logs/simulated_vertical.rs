//! The vertical (thrust) channel of a simulated flight in the onboard
//! logs, from the MAVLink messages of
//! [`crate::mavlink::flight_log_vertical`], the same values at the same
//! instants (written only where the flight has a vertical channel, so a
//! flight without one is logged byte for byte as before):
//!
//! | tlog (MAVLink) | ULog | DataFlash |
//! | --- | --- | --- |
//! | PARAM_VALUE (ArduPilot's names) | header parameters: THR_MDL_FAC, PWM_MAIN_MIN/MAX, CA_ROTOR_COUNT, and MOT_SPIN_MIN/MAX, MOT_BAT_VOLT_MAX (PX4 has no spin range; written so that every format states the same curve) | PARM `Name`, `Value` |
//! | SERVO_OUTPUT_RAW | actuator_outputs `output[0..8]` PWM, `noutputs` 8 | RCOU `C1..C14` |
//! | SYS_STATUS (mV, cA) | battery_status `voltage_v`, `current_a` (V, A; -1 unknown) | BAT `Volt`, `Curr` (V, A), instance 0 |
//! | LOCAL_POSITION_NED `vz` (m/s, down positive) | vehicle_local_position `vz`, `v_z_valid` 1 | CTUN `CRt` (cm/s, up positive, an int16 as ArduCopter logs it) |
//! | RAW_IMU `zacc` | sensor_combined `accelerometer_m_s2[2]` | IMU `AccZ` |

use crate::logs::dataflash::writer::DataFlashWriter;
use crate::logs::ulog::writer::{Fields, UlogWriter};
use crate::mavlink::decode_thrust::servo_channels;
use crate::mavlink::dialect::{MavMessage, SYS_STATUS_DATA};
use crate::mavlink::flight_log_vertical::curve_params;
use crate::thrust_curve::ThrustCurve;
use std::io::{self, Write};

/// The PX4 formats of the vertical channel.
pub const ULOG_FORMATS: [&str; 3] = [
    "actuator_outputs:uint64_t timestamp;uint32_t noutputs;float[16] output;uint8_t[4] _padding0;",
    "battery_status:uint64_t timestamp;float voltage_v;float current_a;float remaining;uint8_t[4] _padding0;",
    "vehicle_local_position:uint64_t timestamp;float vz;bool v_z_valid;uint8_t[3] _padding0;",
];

/// SYS_STATUS's voltage and current in V and A (current -1: unknown).
fn battery(s: &SYS_STATUS_DATA) -> (f32, f32) {
    let v = f32::from(s.voltage_battery) / 1000.0;
    let a = if s.current_battery < 0 {
        -1.0
    } else {
        f32::from(s.current_battery) / 100.0
    };
    (v, a)
}

/// The ULog's vertical topics: their msg_ids.
#[derive(Debug, Clone, Copy)]
pub struct UlogTopics {
    outputs: u16,
    battery: u16,
    position: u16,
}

/// Writes the formats, the parameters of `curve` (PX4's names, module
/// docs) and subscribes the vertical topics.
pub fn ulog_begin<W: Write>(
    log: &mut UlogWriter<W>,
    curve: &ThrustCurve,
    motors: u8,
) -> io::Result<UlogTopics> {
    for f in ULOG_FORMATS {
        log.format(f)?;
    }
    for (name, value) in curve_params(curve, motors) {
        let int = |n: &str, v: i32| (format!("int32_t {n}"), v.to_le_bytes());
        let (key, bytes) = match name {
            "MOT_THST_EXPO" => ("float THR_MDL_FAC".to_string(), value.to_le_bytes()),
            "MOT_PWM_MIN" => int("PWM_MAIN_MIN", value as i32),
            "MOT_PWM_MAX" => int("PWM_MAIN_MAX", value as i32),
            "FRAME_CLASS" => int("CA_ROTOR_COUNT", i32::from(motors)),
            _ => (format!("float {name}"), value.to_le_bytes()),
        };
        log.parameter(&key, &bytes)?;
    }
    Ok(UlogTopics {
        outputs: log.subscribe("actuator_outputs", 0)?,
        battery: log.subscribe("battery_status", 0)?,
        position: log.subscribe("vehicle_local_position", 0)?,
    })
}

/// Writes the ULog record of a vertical-channel message at boot time `boot` us.
pub fn ulog_record<W: Write>(
    log: &mut UlogWriter<W>,
    topics: &UlogTopics,
    msg: &MavMessage,
    boot: u64,
) -> io::Result<()> {
    match msg {
        MavMessage::SERVO_OUTPUT_RAW(s) => {
            let mut p = Fields::new().u64(boot).u32(8);
            for v in servo_channels(s) {
                p = p.f32(f32::from(v));
            }
            log.data(topics.outputs, &p.zeros(8 * 4).0)
        }
        MavMessage::SYS_STATUS(s) => {
            let (v, a) = battery(s);
            let p = Fields::new().u64(boot).f32(v).f32(a).f32(-1.0);
            log.data(topics.battery, &p.0)
        }
        MavMessage::LOCAL_POSITION_NED(lp) => {
            let p = Fields::new().u64(boot).f32(lp.vz).u8(1);
            log.data(topics.position, &p.0)
        }
        _ => Ok(()),
    }
}

/// DataFlash type ids of the vertical channel's messages.
mod df_id {
    pub const RCOU: u8 = 62;
    pub const BAT: u8 = 86;
    pub const PARM: u8 = 32;
    pub const CTUN: u8 = 14;
}

/// Defines the vertical channel's DataFlash messages (ArduCopter 4.5's columns).
pub fn dataflash_begin<W: Write>(log: &mut DataFlashWriter<W>) -> io::Result<()> {
    log.define(
        df_id::RCOU,
        "RCOU",
        "QHHHHHHHHHHHHHH",
        "TimeUS,C1,C2,C3,C4,C5,C6,C7,C8,C9,C10,C11,C12,C13,C14",
    )?;
    log.define(df_id::BAT, "BAT", "QBfff", "TimeUS,Inst,Volt,VoltR,Curr")?;
    log.define(df_id::CTUN, "CTUN", "Qh", "TimeUS,CRt")?;
    log.define(df_id::PARM, "PARM", "QNff", "TimeUS,Name,Value,Default")
}

/// Writes the DataFlash record of a vertical-channel message at boot time `boot` us.
pub fn dataflash_record<W: Write>(
    log: &mut DataFlashWriter<W>,
    msg: &MavMessage,
    boot: u64,
) -> io::Result<()> {
    match msg {
        MavMessage::SERVO_OUTPUT_RAW(s) => {
            let mut p = Fields::new().u64(boot);
            for v in servo_channels(s).into_iter().chain([0; 6]) {
                p = p.u16(v);
            }
            log.write(df_id::RCOU, &p.0)
        }
        MavMessage::SYS_STATUS(s) => {
            let (v, a) = battery(s);
            let p = Fields::new().u64(boot).u8(0).f32(v).f32(v).f32(a);
            log.write(df_id::BAT, &p.0)
        }
        MavMessage::LOCAL_POSITION_NED(lp) => {
            let cm_s = (-f64::from(lp.vz) * 100.0).round().clamp(-32768.0, 32767.0) as i16;
            // an int16 column: its two's-complement bytes
            let p = Fields::new().u64(boot).u16(cm_s as u16);
            log.write(df_id::CTUN, &p.0)
        }
        MavMessage::PARAM_VALUE(pv) => {
            let mut p = Fields::new().u64(boot).0;
            let mut name = pv.param_id.to_str().unwrap_or_default().as_bytes().to_vec();
            name.resize(16, 0);
            p.extend(name);
            let p = Fields(p).f32(pv.param_value).f32(pv.param_value);
            log.write(df_id::PARM, &p.0)
        }
        _ => Ok(()),
    }
}
