//! The thrust channel's inputs on the sixteen real flights of the shared
//! data (read from `../shared/data/real-flight-logs/` beside the checkout;
//! a missing file fails the test): per log, the thrust source and battery
//! message read, the motor count, and that nearly every flight sample
//! (every armed IMU sample where the drag channel's gate passes none)
//! carries a fresh command. docs/thrust-inputs.md has the table these
//! numbers come from (`cargo run --release --example thrust_inputs`).

use massest::ingest::{LogStats, read_log};
use massest::settings;
use massest::thrust_inputs::{BatterySource, ClimbSource, DemandSource, OutputUnit};
use std::path::PathBuf;

fn stats(name: &str) -> LogStats {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/real-flight-logs")
        .join(name);
    let bytes = std::fs::read(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (the shared real flight logs)", path.display()));
    // the lowest IMU rate floor the configuration takes: most ArduCopter logs are 25 Hz
    let mut c = settings::defaults();
    c.input.min_rate_hz = 20.0;
    read_log(&bytes[..], &settings::reader(&c), |_| {}).unwrap()
}

/// What a log is expected to give.
struct Expect {
    name: &'static str,
    motors: Option<OutputUnit>,
    demand: Option<DemandSource>,
    battery: Option<BatterySource>,
    motor_count: Option<u8>,
}

const fn e(
    name: &'static str,
    motors: Option<OutputUnit>,
    demand: Option<DemandSource>,
    battery: Option<BatterySource>,
    motor_count: Option<u8>,
) -> Expect {
    Expect {
        name,
        motors,
        demand,
        battery,
        motor_count,
    }
}

use BatterySource::{Bat, BatteryStatusTopic, Curr};
use DemandSource::{ActuatorControls, Ctun, ThrustSetpoint};
use OutputUnit::{Fraction, Pwm};

const LOGS: [Expect; 16] = [
    e(
        "quiver-pt1_f001_00000087.BIN",
        Some(Pwm),
        Some(Ctun),
        Some(Bat),
        Some(4),
    ),
    e(
        "quiver-pt1_f002_00000090.BIN",
        Some(Pwm),
        Some(Ctun),
        Some(Bat),
        Some(4),
    ),
    e(
        "quiver-pt1_f006_00000108.BIN",
        Some(Pwm),
        Some(Ctun),
        Some(Bat),
        Some(4),
    ),
    e(
        "quiver-pt1_f006_00000130.BIN",
        Some(Pwm),
        Some(Ctun),
        Some(Bat),
        Some(4),
    ),
    e(
        "peterbarker_1.BIN",
        Some(Pwm),
        Some(Ctun),
        Some(Curr),
        Some(4),
    ),
    e(
        "peterbarker_3.BIN",
        Some(Pwm),
        Some(Ctun),
        Some(Curr),
        Some(4),
    ),
    e(
        "ardudiag_log_0036_mechanical_failure.bin",
        Some(Pwm),
        Some(Ctun),
        Some(Curr),
        Some(4),
    ),
    // the Erle PXF logs no battery voltage (CURR Volt 0: no monitor)
    e(
        "erle-pxf_2014-12-05_218.BIN",
        Some(Pwm),
        Some(Ctun),
        None,
        Some(4),
    ),
    e(
        "erle-pxf_2014-11-26_181.BIN",
        Some(Pwm),
        Some(Ctun),
        None,
        Some(4),
    ),
    e(
        "erle-pxf_2014-11-10_103.BIN",
        Some(Pwm),
        Some(Ctun),
        None,
        Some(4),
    ),
    e(
        "auterion_quadrotor_local.ulg",
        Some(Fraction),
        Some(ThrustSetpoint),
        Some(BatteryStatusTopic),
        Some(4),
    ),
    e(
        "fsyr-x8_log_61_2024-2-6-16-27-02.ulg",
        Some(Fraction),
        Some(ThrustSetpoint),
        Some(BatteryStatusTopic),
        Some(8),
    ),
    e(
        "fsyr-x8_log_123_2024-3-1-14-47-02.ulg",
        Some(Fraction),
        Some(ThrustSetpoint),
        Some(BatteryStatusTopic),
        Some(8),
    ),
    e(
        "mengchaoheng-clover4_test3.ulg",
        Some(Pwm),
        Some(ActuatorControls),
        Some(BatteryStatusTopic),
        Some(4),
    ),
    e(
        "ascend-cubeorange_test.ulg",
        Some(Fraction),
        Some(ThrustSetpoint),
        Some(BatteryStatusTopic),
        Some(4),
    ),
    // UAVCAN ESCs: actuator_outputs holds no PWMs (zeros, raw ESC commands), so the demand
    e(
        "auterion_esc_status_log.ulg",
        None,
        Some(ActuatorControls),
        Some(BatteryStatusTopic),
        None,
    ),
];

/// GIVEN each real flight WHEN read THEN the thrust source, battery and
/// motor count are the ones the log carries, and at least 99 % of the
/// flight samples carry a vertical sample (of the armed IMU samples, where
/// the gate passes none: the autonomous flight without a pilot reference
/// and the 8.6 Hz log).
#[test]
fn every_real_flight_gives_its_thrust_channel() {
    for want in &LOGS {
        let st = stats(want.name);
        let v = &st.vertical;
        let c = &v.counters;
        let n = want.name;
        assert_eq!(v.motors, want.motors, "{n}: motors");
        assert_eq!(v.demand, want.demand, "{n}: demand");
        assert_eq!(v.battery, want.battery, "{n}: battery");
        assert_eq!(v.motor_count, want.motor_count, "{n}: motor count");
        let used = st.samples.used;
        let (with, of) = if used > 0 {
            (c.samples, used)
        } else {
            (c.armed_with_command, c.armed_imu)
        };
        assert!(of > 300, "{n}: only {of} samples");
        assert!(
            with as f64 >= 0.99 * of as f64,
            "{n}: {with} of {of} samples with a command"
        );
        if used > 0 {
            let mean = v.mean_collective.unwrap();
            assert!((0.2..0.8).contains(&mean), "{n}: mean command {mean}");
        }
        // the measured climb rate: CTUN CRt on every ArduCopter log,
        // vehicle_local_position on every PX4 one, on nearly every sample
        let climb = if n.ends_with(".ulg") {
            ClimbSource::VehicleLocalPosition
        } else {
            ClimbSource::Ctun
        };
        assert_eq!(v.climb, Some(climb), "{n}: climb rate");
        assert!(
            c.climb_samples as f64 >= 0.99 * c.samples as f64,
            "{n}: {} of {} samples with a climb rate",
            c.climb_samples,
            c.samples
        );
    }
}

/// GIVEN the PX4 flights that log PX4's own hover thrust estimate WHEN
/// their motor fractions are averaged over the flight THEN the mean is
/// within 0.06 of the estimate's mean (a cross-check of the outputs read:
/// THR_MDL_FAC is 0 on these, so a motor fraction is the thrust PX4 means).
#[test]
fn px4_motor_outputs_agree_with_its_hover_thrust_estimate() {
    for n in [
        "auterion_quadrotor_local.ulg",
        "fsyr-x8_log_61_2024-2-6-16-27-02.ulg",
        "fsyr-x8_log_123_2024-3-1-14-47-02.ulg",
        "mengchaoheng-clover4_test3.ulg",
    ] {
        let v = stats(n).vertical;
        let (m, h) = (v.mean_collective.unwrap(), v.mean_hover_thrust.unwrap());
        assert!(
            (m - h).abs() < 0.06,
            "{n}: mean command {m}, hover estimate {h}"
        );
    }
}
