//! The thrust channel decides alike whatever format carries the flight:
//! issue 18's "the same flights written as ULog and DataFlash give the
//! same decisions within 0.5 s". One simulated flight of the mismatch
//! vehicle with a +127 g pick-up, written as a tlog, a ULog and a
//! DataFlash log (motor outputs, battery, and the climb rate the thrust
//! channel's inflow regressor reads: LOCAL_POSITION_NED, vehicle_local_position,
//! CTUN `CRt` in cm/s), replayed with the channel on and a calibration of
//! the same vehicle's unchanged flight.

use massest::calibration::Calibration;
use massest::detect::Severity;
use massest::logs::simulated::{write_dataflash, write_flight, write_ulog};
use massest::mavlink::flight_log::LogOptions;
use massest::pipeline::Channel;
use massest::replay::{Summary, replay};
use massest::settings;
use massest::sim::{PayloadStep, simulate};

mod support;
use support::thrust_sim::{MASS, scenario};

fn calibration() -> Calibration {
    let s = scenario(5);
    let mut bytes = Vec::new();
    write_flight(&mut bytes, &s, &simulate(&s), &LogOptions::default()).unwrap();
    let d = settings::defaults();
    massest::calibrate_logs::calibrate(
        vec![("cal".to_string(), MASS, &bytes[..])],
        &settings::calibrate(&d, None),
        &settings::driver(&d),
        0,
    )
    .unwrap()
}

/// The first thrust change's time and the first LAND NOW's, log seconds.
fn decisions(s: &Summary) -> (f64, f64) {
    let change = s
        .changes
        .iter()
        .find(|c| c.channel == Channel::Thrust)
        .map(|c| c.detected_t_s);
    let land = s
        .alerts
        .iter()
        .find(|a| a.severity == Severity::Critical)
        .map(|a| a.t_s);
    (change.expect("a thrust change"), land.expect("a LAND NOW"))
}

/// GIVEN a +127 g pick-up at 45 s written in the three formats WHEN each
/// is replayed with the thrust channel on THEN each decides the change and
/// LAND NOW within 2 s of the pick-up, and the three agree within 0.5 s.
#[test]
fn the_three_formats_decide_within_half_a_second() {
    let cal = calibration();
    assert!(cal.thrust.is_some(), "the calibration's thrust part");
    let mut s = scenario(6);
    s.payload = Some(PayloadStep {
        at_s: 45.0,
        kg: 0.127,
    });
    let flight = simulate(&s);
    let opts = LogOptions::default();
    let mut c = settings::defaults();
    c.estimator.thrust_channel = true;
    let cfg = settings::replay(&c);
    let mut got = Vec::new();
    for format in ["tlog", "ulog", "dataflash"] {
        let mut b = Vec::new();
        let takeoff = match format {
            "tlog" => write_flight(&mut b, &s, &flight, &opts),
            "ulog" => write_ulog(&mut b, &s, &flight, &opts),
            _ => write_dataflash(&mut b, &s, &flight, &opts),
        }
        .unwrap();
        let summary = replay(&b[..], format, &cfg, Some(&cal), |_| {}).unwrap();
        let (change, land) = decisions(&summary);
        let pick_up = takeoff + 45.0;
        eprintln!("{format}: change {change:.2} s, LAND NOW {land:.2} s, pick-up {pick_up:.2} s");
        assert!(
            change > pick_up && land - pick_up <= 2.0,
            "{format}: change {change}, LAND NOW {land}, pick-up {pick_up}"
        );
        got.push((change - pick_up, land - pick_up));
    }
    for (a, b) in got.iter().zip(&got[1..]) {
        assert!(
            (a.0 - b.0).abs() <= 0.5 && (a.1 - b.1).abs() <= 0.5,
            "{got:?}"
        );
    }
}
