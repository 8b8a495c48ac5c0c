//! A simulated flight as a ground station (tlog), PX4 (ULog) or ArduPilot
//! (DataFlash) would log it: the MAVLink messages of
//! [`crate::mavlink::flight_log::flight_messages`] as a tlog, and the same
//! messages onboard, the same values at
//! the same instants and in the same order, in each autopilot's topics and
//! units, so that a replay of either gives the tlog's estimate.
//!
//! | tlog (MAVLink) | ULog topic | DataFlash message |
//! | --- | --- | --- |
//! | HEARTBEAT 1 Hz (armed) | vehicle_status `arming_state`, vehicle_land_detected `landed`, 1 Hz | EV 10 / 11 and ARM at arming and disarming, MODE at start |
//! | RAW_IMU (milli-g, mrad/s) at the IMU rate | sensor_combined (m/s^2, rad/s) | IMU (m/s^2, rad/s), instance 0 |
//! | RC_CHANNELS 50 Hz | input_rc `values`, manual_control_setpoint sticks, vehicle_attitude_setpoint `q_d` | RCIN `C1..C14`, ATT `DesRoll`, `DesPitch` (deg) |
//!
//! and, where the flight has a vertical channel, its messages as
//! [`crate::logs::simulated_vertical`] writes them.

use crate::logs::dataflash::writer::DataFlashWriter;
use crate::logs::simulated_vertical as vertical;
use crate::logs::tlog::TlogWriter;
use crate::logs::ulog::writer::{FieldOrder, Fields, UlogWriter};
use crate::mavlink::dialect::{MavMessage, RAW_IMU_DATA, RC_CHANNELS_DATA};
use crate::mavlink::flight_log::{
    BOOT_OFFSET_US, LOG_EPOCH_US, LogOptions, STICK_RAD, flight_messages, is_armed, takeoff_s,
};
use crate::sim::{Flight, Scenario};
use crate::units::{G0, quat_of_roll_pitch, stick_of_pwm};
use std::io::{self, Write};

/// The PX4 formats written (v1.14 field names; only the fields used, and
/// the ones beside them a reader must skip).
const ULOG_FORMATS: [&str; 6] = [
    "sensor_combined:uint64_t timestamp;float[3] gyro_rad;uint32_t gyro_integral_dt;int32_t accelerometer_timestamp_relative;float[3] accelerometer_m_s2;uint32_t accelerometer_integral_dt;uint8_t accelerometer_clipping;uint8_t gyro_clipping;uint8_t accel_calibration_count;uint8_t gyro_calibration_count;",
    "vehicle_status:uint64_t timestamp;uint64_t armed_time;uint64_t takeoff_time;uint8_t arming_state;uint8_t latest_arming_reason;uint8_t latest_disarming_reason;uint8_t nav_state;uint8_t vehicle_type;uint8_t[3] _padding0;",
    "vehicle_land_detected:uint64_t timestamp;bool freefall;bool ground_contact;bool maybe_landed;bool landed;uint8_t[4] _padding0;",
    "input_rc:uint64_t timestamp;uint64_t timestamp_last_signal;int32_t rssi;uint16_t rc_lost_frame_count;uint16_t rc_total_frame_count;uint16_t rc_ppm_frame_length;uint16_t[18] values;uint8_t channel_count;bool rc_failsafe;bool rc_lost;uint8_t input_source;uint8_t[4] _padding0;",
    "manual_control_setpoint:uint64_t timestamp;uint64_t timestamp_sample;float roll;float pitch;float yaw;float throttle;float flaps;float aux1;float aux2;float aux3;float aux4;float aux5;float aux6;bool valid;uint8_t data_source;bool sticks_moving;uint8_t[5] _padding0;",
    "vehicle_attitude_setpoint:uint64_t timestamp;float yaw_sp_move_rate;float[4] q_d;float[3] thrust_body;bool reset_integral;bool fw_control_yaw_wheel;uint8_t[6] _padding0;",
];

/// RAW_IMU's milli-rad/s and milli-g as rad/s and m/s^2, the values the
/// tlog's reader makes of them: the same samples in every format.
fn imu_si(r: &RAW_IMU_DATA) -> ([f32; 3], [f32; 3]) {
    let g = |v: i16| (f64::from(v) / 1000.0) as f32;
    let a = |v: i16| (f64::from(v) * G0 / 1000.0) as f32;
    (
        [g(r.xgyro), g(r.ygyro), g(r.zgyro)],
        [a(r.xacc), a(r.yacc), a(r.zacc)],
    )
}

/// The RC channels 1 to 8, then zeros up to `n`.
fn channels(c: &RC_CHANNELS_DATA, n: usize) -> Vec<u16> {
    let mut ch = vec![
        c.chan1_raw,
        c.chan2_raw,
        c.chan3_raw,
        c.chan4_raw,
        c.chan5_raw,
        c.chan6_raw,
        c.chan7_raw,
        c.chan8_raw,
    ];
    ch.resize(n, 0);
    ch
}

/// The simulated RC's stick (1500 +- 500 us).
fn stick(pwm: u16) -> f64 {
    stick_of_pwm(f64::from(pwm), 1000.0, 2000.0)
}

/// Writes `flight` (simulated from `scenario`) as a tlog. Returns the log
/// time of take-off, s since the first record.
pub fn write_flight<W: Write>(
    w: W,
    scenario: &Scenario,
    flight: &Flight,
    opts: &LogOptions,
) -> io::Result<f64> {
    let mut log = TlogWriter::new(w);
    for (t_us, msg) in flight_messages(scenario, flight, opts) {
        log.write(LOG_EPOCH_US + t_us, opts.version, opts.system_id, 1, &msg)?;
    }
    log.finish()?;
    Ok(takeoff_s(scenario, opts))
}

/// Writes `flight` as a PX4 ULog file. Returns the log time of take-off,
/// s since the log's start.
pub fn write_ulog<W: Write>(
    w: W,
    scenario: &Scenario,
    flight: &Flight,
    opts: &LogOptions,
) -> io::Result<f64> {
    write_ulog_in_order(w, scenario, flight, opts, FieldOrder::AsGiven)
}

/// [`write_ulog`] with every format's fields laid out in `order` (the
/// same flight, the same values; only the layout differs).
pub fn write_ulog_in_order<W: Write>(
    w: W,
    scenario: &Scenario,
    flight: &Flight,
    opts: &LogOptions,
    order: FieldOrder,
) -> io::Result<f64> {
    let mut log = UlogWriter::with_field_order(w, BOOT_OFFSET_US, order)?;
    log.info("char[3] sys_name", b"PX4")?;
    log.info("char[11] ver_hw", b"MASSEST_SIM")?;
    for f in ULOG_FORMATS {
        log.format(f)?;
    }
    let imu = log.subscribe("sensor_combined", 0)?;
    let status = log.subscribe("vehicle_status", 0)?;
    let land = log.subscribe("vehicle_land_detected", 0)?;
    let rc = log.subscribe("input_rc", 0)?;
    let manual = log.subscribe("manual_control_setpoint", 0)?;
    let att_sp = log.subscribe("vehicle_attitude_setpoint", 0)?;
    let thrust = match &flight.vertical {
        Some(v) => Some(vertical::ulog_begin(&mut log, &opts.curve, v.motor_count)?),
        None => None,
    };
    let mut armed_at = 0u64;
    for (t_us, msg) in flight_messages(scenario, flight, opts) {
        let boot = BOOT_OFFSET_US + t_us;
        match msg {
            MavMessage::HEARTBEAT(h) => {
                let armed = is_armed(&h);
                if armed && armed_at == 0 {
                    armed_at = boot;
                }
                let p = Fields::new()
                    .u64(boot)
                    .u64(if armed { armed_at } else { 0 })
                    .u64(if armed { armed_at } else { 0 })
                    .u8(if armed { 2 } else { 1 })
                    .zeros(2)
                    .u8(if armed { 1 } else { 4 }) // nav_state: altctl, auto-loiter
                    .u8(2); // rotary wing
                log.data(status, &p.0)?;
                let p = Fields::new()
                    .u64(boot)
                    .u8(0)
                    .u8(u8::from(!armed))
                    .u8(u8::from(!armed))
                    .u8(u8::from(!armed));
                log.data(land, &p.0)?;
            }
            MavMessage::RAW_IMU(r) => {
                let (g, a) = imu_si(&r);
                let p = Fields::new()
                    .u64(r.time_usec)
                    .f32(g[0])
                    .f32(g[1])
                    .f32(g[2])
                    .u32(5000)
                    .i32(0)
                    .f32(a[0])
                    .f32(a[1])
                    .f32(a[2])
                    .u32(5000)
                    .zeros(4);
                log.data(imu, &p.0)?;
            }
            MavMessage::RC_CHANNELS(c) => {
                let mut p = Fields::new()
                    .u64(boot)
                    .u64(boot)
                    .i32(100)
                    .u16(0)
                    .u16(0)
                    .u16(0);
                for v in channels(&c, 18) {
                    p = p.u16(v);
                }
                let p = p.u8(8).u8(0).u8(0).u8(1);
                log.data(rc, &p.0)?;
                let (roll, pitch) = (stick(c.chan1_raw), stick(c.chan2_raw));
                let p = Fields::new()
                    .u64(boot)
                    .u64(boot)
                    .f32(roll as f32)
                    .f32(pitch as f32)
                    .f32(0.0)
                    .f32(0.5)
                    .zeros(7 * 4)
                    .u8(1)
                    .u8(1)
                    .u8(u8::from(roll != 0.0 || pitch != 0.0));
                log.data(manual, &p.0)?;
                let q = quat_of_roll_pitch(roll * STICK_RAD, pitch * STICK_RAD).map(|v| v as f32);
                let p = Fields::new()
                    .u64(boot)
                    .f32(0.0)
                    .f32(q[0])
                    .f32(q[1])
                    .f32(q[2])
                    .f32(q[3])
                    .f32(0.0)
                    .f32(0.0)
                    .f32(-0.5)
                    .zeros(2);
                log.data(att_sp, &p.0)?;
            }
            m => {
                if let Some(t) = &thrust {
                    vertical::ulog_record(&mut log, t, &m, boot)?;
                }
            }
        }
    }
    log.finish()?;
    Ok(takeoff_s(scenario, opts))
}

/// DataFlash type ids (ArduCopter's own where it has fixed ones).
mod df_id {
    pub const MSG: u8 = 91;
    pub const MODE: u8 = 11;
    pub const EV: u8 = 94;
    pub const ARM: u8 = 13;
    pub const IMU: u8 = 4;
    pub const RCIN: u8 = 48;
    pub const ATT: u8 = 35;
}

/// Writes `flight` as an ArduPilot DataFlash log. Returns the log time of
/// take-off, s since the first record.
pub fn write_dataflash<W: Write>(
    w: W,
    scenario: &Scenario,
    flight: &Flight,
    opts: &LogOptions,
) -> io::Result<f64> {
    use df_id::*;
    let mut log = DataFlashWriter::new(w)?;
    log.define(MSG, "MSG", "QZ", "TimeUS,Message")?;
    log.define(MODE, "MODE", "QMBB", "TimeUS,Mode,ModeNum,Rsn")?;
    log.define(EV, "EV", "QB", "TimeUS,Id")?;
    log.define(
        ARM,
        "ARM",
        "QBIBB",
        "TimeUS,ArmState,ArmChecks,Forced,Method",
    )?;
    log.define(
        IMU,
        "IMU",
        "QBffffffIIfBBHH",
        "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz",
    )?;
    log.define(
        RCIN,
        "RCIN",
        "QHHHHHHHHHHHHHH",
        "TimeUS,C1,C2,C3,C4,C5,C6,C7,C8,C9,C10,C11,C12,C13,C14",
    )?;
    log.define(
        ATT,
        "ATT",
        "QffffffffB",
        "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw,AEKF",
    )?;
    if flight.vertical.is_some() {
        vertical::dataflash_begin(&mut log)?;
    }
    let mut armed = false;
    let mut started = false;
    // the vehicle's attitude, deg, from the ATTITUDE message before each RC one
    let mut attitude = (0.0f32, 0.0f32);
    for (t_us, msg) in flight_messages(scenario, flight, opts) {
        let boot = BOOT_OFFSET_US + t_us;
        match msg {
            MavMessage::HEARTBEAT(h) => {
                if !started {
                    started = true;
                    let mut m = Fields::new().u64(boot).0;
                    m.extend(
                        format!("{:<64}", "ArduCopter V4.5 (massest simulate)")
                            .bytes()
                            .take(64),
                    );
                    log.write(MSG, &m)?;
                    // Stabilize, ModeNum 0, set by RC
                    log.write(MODE, &Fields::new().u64(boot).u8(0).u8(0).u8(1).0)?;
                }
                let now = is_armed(&h);
                if now != armed {
                    armed = now;
                    log.write(EV, &Fields::new().u64(boot).u8(if now { 10 } else { 11 }).0)?;
                    log.write(
                        ARM,
                        &Fields::new()
                            .u64(boot)
                            .u8(u8::from(now))
                            .u32(0)
                            .u8(0)
                            .u8(0)
                            .0,
                    )?;
                }
            }
            MavMessage::RAW_IMU(r) => {
                let (g, a) = imu_si(&r);
                let p = Fields::new()
                    .u64(r.time_usec)
                    .u8(0)
                    .f32(g[0])
                    .f32(g[1])
                    .f32(g[2])
                    .f32(a[0])
                    .f32(a[1])
                    .f32(a[2])
                    .u32(0)
                    .u32(0)
                    .f32(25.0)
                    .u8(1)
                    .u8(1)
                    .u16(200)
                    .u16(200);
                log.write(IMU, &p.0)?;
            }
            MavMessage::ATTITUDE(a) => attitude = (a.roll.to_degrees(), a.pitch.to_degrees()),
            MavMessage::RC_CHANNELS(c) => {
                let mut p = Fields::new().u64(boot);
                for v in channels(&c, 14) {
                    p = p.u16(v);
                }
                log.write(RCIN, &p.0)?;
                let (roll, pitch) = (stick(c.chan1_raw), stick(c.chan2_raw));
                let deg = |s: f64| (s * 45.0) as f32;
                let p = Fields::new()
                    .u64(boot)
                    .f32(deg(roll))
                    .f32(attitude.0)
                    .f32(deg(pitch))
                    .f32(attitude.1)
                    .zeros(4 * 4)
                    .u8(1);
                log.write(ATT, &p.0)?;
            }
            m => vertical::dataflash_record(&mut log, &m, boot)?,
        }
    }
    log.finish()?;
    Ok(takeoff_s(scenario, opts))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::logs::tlog::TlogReader;
    use crate::sim::simulate;

    #[test]
    fn simulated_log_has_the_stated_streams_and_rates() {
        let s = Scenario::paper(0.455, 1).with_duration(10.0);
        let f = simulate(&s);
        let mut bytes = Vec::new();
        let takeoff = write_flight(&mut bytes, &s, &f, &LogOptions::default()).unwrap();
        assert_eq!(takeoff, 5.0);
        let mut r = TlogReader::new(&bytes[..]);
        while r.next_record().unwrap().is_some() {}
        let st = r.stats();
        assert_eq!(st.by_type["RAW_IMU"], 4000); // 20 s at 200 Hz
        assert_eq!(st.by_type["RC_CHANNELS"], 1000);
        assert_eq!(st.by_type["ATTITUDE"], 1000);
        assert_eq!(st.by_type["HEARTBEAT"], 20);
        assert_eq!(st.corrupt, 0);
    }
}
