//! The pipeline on simulated flights: quiet when nothing changes, a
//! payload found, warned of and LAND NOW after it.

use massest::pipeline::{Output, Pipeline};

use massest::detect::Severity;
use massest::sim::{PayloadStep, Scenario, simulate};

fn run_flight(payload: Option<PayloadStep>, seed: u64) -> (Vec<Output>, Pipeline) {
    let cfg = massest::settings::defaults();
    let mut cal = Scenario::paper(0.455, seed);
    cal.pitch = true;
    let ccfg = massest::settings::calibrate(&cfg, None);
    let laws =
        massest::calibrate::calibrate_samples("cal", 0.455, simulate(&cal).samples(), &ccfg, 0)
            .unwrap()
            .laws();
    let mut s = Scenario::paper(0.455, seed + 100).with_duration(60.0);
    s.pitch = true;
    s.payload = payload;
    let f = simulate(&s);
    let mut pipe = Pipeline::new(massest::settings::pipeline(&cfg), s.ts, 2, Some(laws)).unwrap();
    let out = f
        .samples()
        .iter()
        .filter_map(|x| pipe.push(x.sensor_s, &x.axes))
        .collect();
    (out, pipe)
}

/// GIVEN a calibrated vehicle WHEN it flies unchanged THEN no alert, one
/// segment, and the mass stays within its stated uncertainty.
#[test]
fn unchanged_flight_is_quiet_and_right() {
    let (out, pipe) = run_flight(None, 21);
    let alerts: Vec<_> = out.iter().flat_map(|o| o.alerts.clone()).collect();
    assert!(
        alerts.iter().all(|a| a.severity == Severity::Info),
        "{alerts:?}"
    );
    assert!(pipe.changes().is_empty(), "{:?}", pipe.changes());
    assert_eq!(pipe.segments().len(), 1);
    let last = out.last().unwrap().mass.unwrap();
    assert!((last.mass - 0.455).abs() < 4.0 * last.sd(), "{last:?}");
}

/// GIVEN a 127 g pick-up at 25 s WHEN tracked THEN the change is found
/// near 25 s, a payload warning and LAND NOW (582 g > 550 g) follow it,
/// nothing comes before it, and the new segment starts at the change.
#[test]
fn payload_pick_up_raises_warning_then_land_now() {
    let (out, pipe) = run_flight(
        Some(PayloadStep {
            at_s: 25.0,
            kg: 0.127,
        }),
        22,
    );
    let alerts: Vec<_> = out.iter().flat_map(|o| o.alerts.clone()).collect();
    assert!(
        alerts
            .iter()
            .all(|a| a.t_s > 25.0 || a.severity == Severity::Info),
        "{alerts:?}"
    );
    let warn = alerts.iter().find(|a| a.severity == Severity::Warning);
    assert!(warn.is_some_and(|w| w.t_s < 35.0), "{alerts:?}");
    let land = alerts.iter().find(|a| a.severity == Severity::Critical);
    assert!(land.is_some_and(|w| w.t_s < 40.0), "{alerts:?}");
    let c = pipe.changes()[0];
    assert!((c.t_s - 25.0).abs() <= 2.0, "{c:?}");
    assert!(
        (c.delta.unwrap().mass - 0.127).abs() < 4.0 * c.delta.unwrap().sd(),
        "{c:?}"
    );
    let last = out.last().unwrap().mass.unwrap();
    assert!((last.mass - 0.582).abs() < 4.0 * last.sd(), "{last:?}");
    assert_eq!(pipe.segments().len(), 2);
}
