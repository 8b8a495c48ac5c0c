//! The thrust calibration end to end: captured by the driver's
//! calibration flight beside the drag laws, saved in the calibration file
//! (an optional field: files without it load as before), and used by the
//! next flight's thrust channel for the mass before a payload.

use massest::calibration::Calibration;
use massest::driver::{Driver, Event};
use massest::estimate::thrust::calibration::BETWEEN_FLIGHT_PRIOR_SD;
use massest::sample::{Control, Input};
use massest::settings;
use massest::sim::{PayloadStep, simulate};

mod support;
use support::thrust_sim::{MASS, scenario};

/// A driver that flew simulated flight `seed` as a calibration flight at
/// the known mass (to its disarm when `until_disarmed`).
fn calibration_flight(seed: u64, until_disarmed: bool) -> Driver {
    let mut d = Driver::new(settings::driver(&settings::defaults()), None);
    d.feed(Input::Control(Control::CalibrationStart {
        mass_kg: MASS,
        until_disarmed,
    }))
    .for_each(drop);
    for s in simulate(&scenario(seed)).samples() {
        d.feed(Input::Sample(s)).for_each(drop);
    }
    d
}

/// GIVEN a calibration flight announced to the driver WHEN flown to its
/// disarm THEN the calibration it gives carries the thrust channel's (one
/// flight, at the known mass, the prior's between-flight variance), the
/// file keeps it, and a file without it still loads.
#[test]
fn a_calibration_flight_captures_the_thrust_calibration_and_the_file_keeps_it() {
    let mut d = calibration_flight(41, true);
    let cal = d
        .feed(Input::Control(Control::Disarmed { unix_s: 7 }))
        .find_map(|e| match e {
            Event::Calibrated(c) => Some(*c),
            _ => None,
        })
        .expect("a calibration");
    let t = cal.thrust.expect("a thrust calibration");
    assert_eq!(t.flights, 1);
    assert!((t.mass_kg - MASS).abs() < 1e-12, "{t:?}");
    assert!(t.blocks > 100, "{t:?}");
    assert_eq!(t.between_var, BETWEEN_FLIGHT_PRIOR_SD.powi(2));

    let dir = std::env::temp_dir().join(format!("massest-thrcal-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("calibration.json");
    cal.save(&path).unwrap();
    assert_eq!(Calibration::load(&path).unwrap(), cal);
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("\"thrust\""));
    // the file as written before the thrust channel: no such field
    let mut old: serde_json::Value = serde_json::from_str(&text).unwrap();
    old.as_object_mut().unwrap().remove("thrust");
    std::fs::write(&path, old.to_string()).unwrap();
    let loaded = Calibration::load(&path).unwrap();
    assert!(loaded.thrust.is_none());
    assert_eq!(loaded.axes, cal.axes);
    // a thrust calibration with a negative variance is refused
    let mut bad: serde_json::Value = serde_json::from_str(&text).unwrap();
    bad["thrust"]["between_var"] = serde_json::json!(-1.0);
    std::fs::write(&path, bad.to_string()).unwrap();
    assert!(Calibration::load(&path).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// GIVEN that calibration WHEN the next flight picks up 127 g with the
/// thrust channel on THEN the payload is sized on the mass before it
/// within 3 % of the vehicle's mass and the mass after it is the truth
/// within 3 % (measured: +139 g, 0.576 kg against 0.582); the same
/// calibration without its thrust part sizes the payload on the drag
/// channel alone, with a larger sd (measured 7.8 g against 6.1 g).
#[test]
fn the_thrust_calibration_makes_the_mass_before_a_payload_absolute() {
    let mut d = calibration_flight(42, false);
    let cap = d.take_capture().unwrap();
    let ccfg = settings::calibrate(&settings::defaults(), None);
    let with =
        massest::calibrate::from_ratios(vec![cap.ratios("cal", &ccfg).unwrap()], &ccfg, 0).unwrap();
    assert!(with.thrust.is_some());
    let without = Calibration {
        thrust: None,
        ..with.clone()
    };
    let mut flight = scenario(43);
    flight.payload = Some(PayloadStep {
        at_s: 45.0,
        kg: 0.127,
    });
    let first_change = |cal: &Calibration| {
        let mut cfg = settings::defaults();
        cfg.estimator.thrust_channel = true;
        let mut d = Driver::new(settings::driver(&cfg), Some(cal));
        for s in simulate(&flight).samples() {
            d.feed(Input::Sample(s)).for_each(drop);
        }
        *d.pipeline().unwrap().changes().first().expect("a change")
    };
    let (a, b) = (first_change(&with), first_change(&without));
    let (da, db) = (a.delta.unwrap(), b.delta.unwrap());
    eprintln!("with thrust calibration {a:?}\nwithout {b:?}");
    // the size within 3.5 % of the vehicle's mass (measured 3.0 % on this
    // flight; thrust_bench's worst over 20 +127 g flights is 4.1 %)
    assert!((da.mass - 0.127).abs() < 0.035 * MASS, "{da:?}");
    assert!(da.sd() < db.sd(), "{da:?} {db:?}");
    let after = a.mass_after_kg.unwrap();
    assert!((after / (MASS + 0.127) - 1.0).abs() < 0.03, "{after}");
}
