//! The segment estimator end to end through the pipeline, on fixed seeds:
//! an unchanged long flight stays quiet and grows more precise, a pick-up
//! is found at its time and reported with its size, a change between
//! flights is reported at take-off, a mismatched vehicle raises nothing
//! and states an honest sd, and memory is bounded by the segment cap.
//! Tolerances are drawn from the Monte Carlo spread of docs/segments.sh
//! (docs/results.md): e.g. LAND NOW after +127 g at a median of 12 s,
//! worst 38 s over 20 flights.

use massest::calibrate::calibrate_samples;
use massest::detect::Severity;
use massest::drag_law::DragLaw;
use massest::pipeline::{Output, Pipeline, PipelineConfig};
use massest::sample::{AxisSample, AxisSeries};
use massest::settings;
use massest::sim::{Flight, Mismatch, PayloadStep, Scenario, simulate};

/// The paper scenario's sample time, s.
const TS: f64 = 0.005;

fn laws(pitch: bool, mismatch: Mismatch) -> Vec<DragLaw> {
    let mut s = Scenario::paper(0.455, 900).with_duration(90.0);
    s.pitch = pitch;
    s.mismatch = mismatch;
    let cfg = settings::calibrate(&settings::defaults(), None);
    calibrate_samples("cal", 0.455, simulate(&s).samples(), &cfg, 0)
        .unwrap()
        .laws()
}

fn fly(pipe: &mut Pipeline, f: &Flight, t0: f64) -> Vec<Output> {
    let sample = |a: &AxisSeries, k: usize| AxisSample {
        gyro: a.gyro[k],
        accel: a.accel[k],
        reference: a.reference[k],
    };
    (0..f.roll.len())
        .filter_map(|k| {
            let mut axes = vec![sample(&f.roll, k)];
            axes.extend(f.pitch.as_ref().map(|p| sample(p, k)));
            pipe.push(t0 + k as f64 * f.ts, &axes)
        })
        .collect()
}

fn flight(mass: f64, seconds: f64, seed: u64, pitch: bool, payload: Option<PayloadStep>) -> Flight {
    let mut s = Scenario::paper(mass, seed).with_duration(seconds);
    s.pitch = pitch;
    s.payload = payload;
    simulate(&s)
}

fn config() -> PipelineConfig {
    let mut c = settings::pipeline(&settings::defaults());
    c.detector.payload_step_kg = 0.04;
    c
}

fn first(out: &[Output], sev: Severity) -> Option<f64> {
    out.iter()
        .flat_map(|o| &o.alerts)
        .find(|a| a.severity == sev)
        .map(|a| a.t_s)
}

/// GIVEN an unchanged 10-minute flight WHEN replayed THEN no alert, one
/// segment, and the ratio's sd at the end is well below its sd at 90 s (the
/// segment uses all the data, not a window; 1 / sqrt(T) would give 0.39).
/// The mass's sd keeps the calibration flight's share.
#[test]
fn unchanged_long_flight_is_quiet_and_grows_precise() {
    let mut pipe = Pipeline::new(config(), TS, 1, Some(laws(false, Mismatch::default()))).unwrap();
    let out = fly(&mut pipe, &flight(0.455, 600.0, 5101, false, None), 0.0);
    assert!(first(&out, Severity::Warning).is_none() && first(&out, Severity::Critical).is_none());
    assert!(pipe.changes().is_empty());
    assert_eq!(pipe.segments().len(), 1);
    let ratio_sd = |o: &Output| o.ratio[0].unwrap().sd();
    let at_90 = ratio_sd(out.iter().find(|o| o.t_s >= 90.0).unwrap());
    let last = out.last().unwrap();
    assert!(
        ratio_sd(last) < 0.55 * at_90,
        "sd {} at the end, {at_90} at 90 s",
        ratio_sd(last)
    );
    let end = last.mass.unwrap();
    assert!((end.mass - 0.455).abs() < 3.0 * end.sd(), "{end:?}");
}

/// GIVEN +127 g at 45 s of a 90 s flight (one axis) WHEN replayed THEN the
/// change is found within 3 s of its time, sized within 4 sd, warned
/// within 15 s and LAND NOW within 40 s, with nothing before the pick-up.
#[test]
fn pick_up_is_found_at_its_time_and_lands() {
    for seed in [1, 2, 3] {
        let step = PayloadStep {
            at_s: 45.0,
            kg: 0.127,
        };
        let mut pipe =
            Pipeline::new(config(), TS, 1, Some(laws(false, Mismatch::default()))).unwrap();
        let out = fly(
            &mut pipe,
            &flight(0.455, 90.0, seed, false, Some(step)),
            0.0,
        );
        let before = out
            .iter()
            .flat_map(|o| &o.alerts)
            .filter(|a| a.t_s < 45.0 && a.severity != Severity::Info)
            .count();
        assert_eq!(before, 0, "seed {seed}");
        let c = pipe.changes()[0];
        assert!((c.t_s - 45.0).abs() <= 3.0, "seed {seed}: {c:?}");
        let (d, sd) = (c.delta.unwrap().mass, c.delta.unwrap().sd());
        assert!((d - 0.127).abs() < 4.0 * sd, "seed {seed}: {c:?}");
        assert!(
            first(&out, Severity::Warning).unwrap() - 45.0 <= 15.0,
            "seed {seed}"
        );
        assert!(
            first(&out, Severity::Critical).unwrap() - 45.0 <= 40.0,
            "seed {seed}"
        );
        let segs = pipe.segments();
        assert_eq!(segs.len(), 2, "seed {seed}");
        assert_eq!(
            segs[1].t_start_s, c.t_s,
            "the new segment starts at the change"
        );
    }
}

/// GIVEN +55 g at 45 s on two axes WHEN replayed THEN a warning within 25 s.
#[test]
fn small_pick_up_on_two_axes_is_warned() {
    let step = PayloadStep {
        at_s: 45.0,
        kg: 0.055,
    };
    let mut pipe = Pipeline::new(config(), TS, 2, Some(laws(true, Mismatch::default()))).unwrap();
    let out = fly(&mut pipe, &flight(0.455, 90.0, 4, true, Some(step)), 0.0);
    let w = first(&out, Severity::Warning).expect("a payload warning");
    assert!((45.0..=70.0).contains(&w), "warned at {w}");
    assert!(
        first(&out, Severity::Critical).is_none(),
        "0.510 kg is below the limit"
    );
}

/// GIVEN a flight at 0.455 kg, a landing, then a flight at 0.582 kg WHEN
/// replayed THEN the second flight's first segment is compared with the
/// first's and the pick-up on the ground is reported at take-off.
#[test]
fn payload_picked_up_on_the_ground_is_reported_at_take_off() {
    let mut pipe = Pipeline::new(config(), TS, 1, Some(laws(false, Mismatch::default()))).unwrap();
    fly(&mut pipe, &flight(0.455, 60.0, 11, false, None), 0.0);
    pipe.break_segment();
    let out = fly(&mut pipe, &flight(0.582, 60.0, 12, false, None), 100.0);
    let c = pipe.changes()[0];
    assert_eq!(c.t_s, 100.0, "the change is dated at take-off: {c:?}");
    assert!(
        (c.delta.unwrap().mass - 0.127).abs() < 4.0 * c.delta.unwrap().sd(),
        "{c:?}"
    );
    assert!(first(&out, Severity::Warning).is_some());
    assert_eq!(pipe.segments().len(), 2);
}

/// GIVEN the mismatch vehicle (rotor drag on thrust, body drag, gusts,
/// climb) flying unchanged WHEN replayed THEN no payload warning and the
/// truth within 3 stated sd.
#[test]
fn mismatched_vehicle_raises_nothing_and_states_an_honest_sd() {
    let mm = Mismatch::test_vehicle();
    let laws = laws(false, mm);
    for seed in [21, 22, 23, 24] {
        let mut s = Scenario::paper(0.455, seed).with_duration(90.0);
        s.mismatch = mm;
        let mut pipe = Pipeline::new(config(), TS, 1, Some(laws.clone())).unwrap();
        let out = fly(&mut pipe, &simulate(&s), 0.0);
        assert!(first(&out, Severity::Warning).is_none(), "seed {seed}");
        let m = out.last().unwrap().mass.unwrap();
        assert!((m.mass - 0.455).abs() < 3.0 * m.sd(), "seed {seed}: {m:?}");
    }
}

/// GIVEN a 200 s flight and a 60 s segment cap WHEN replayed THEN the
/// segment never spans more than the cap.
#[test]
fn the_segment_is_capped() {
    let mut c = config();
    c.max_segment_s = 60.0;
    let mut pipe = Pipeline::new(c, TS, 1, Some(laws(false, Mismatch::default()))).unwrap();
    let out = fly(&mut pipe, &flight(0.455, 200.0, 31, false, None), 0.0);
    let last = out.last().unwrap();
    let span = last.t_s - last.segment_start_s.unwrap();
    assert!((59.0..=61.0).contains(&span), "segment spans {span} s");
}
