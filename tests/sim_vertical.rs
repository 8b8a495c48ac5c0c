//! The simulator's vertical (thrust) channel: altitude hold, payload and
//! thrust-loss events, battery sag, the measured specific force against
//! its closed form, and the lateral axes untouched by it.

use massest::model::G;
use massest::sim::{
    Flight, Mismatch, PayloadStep, Scenario, ThrustLoss, VerticalScenario, VerticalTruth,
    motors::Frame, simulate, simulate_with_truth,
};
use massest::thrust_curve::ThrustCurve;

const TS: f64 = 0.005;

fn scenario(seconds: f64, seed: u64) -> Scenario {
    let mut s = Scenario::paper(0.455, seed).with_duration(seconds);
    s.vertical = Some(VerticalScenario::quad(0.455));
    s
}

/// The 55 s flight with +127 g (+28 %) picked up at 25 s.
fn with_payload(seed: u64) -> Scenario {
    let mut s = scenario(55.0, seed);
    s.payload = Some(PayloadStep {
        at_s: 25.0,
        kg: 0.127,
    });
    s
}

fn run(s: &Scenario) -> (Flight, VerticalTruth) {
    let (f, t) = simulate_with_truth(s);
    (f, t.expect("the vertical channel was asked for"))
}

/// Samples of `[from_s, to_s)`.
fn window(from_s: f64, to_s: f64) -> std::ops::Range<usize> {
    (from_s / TS).round() as usize..(to_s / TS).round() as usize
}

fn mean(x: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = x.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    s / n as f64
}

/// Mean over a window of each motor's output.
fn mean_outputs(f: &Flight, w: std::ops::Range<usize>) -> Vec<f64> {
    let v = f.vertical.as_ref().unwrap();
    (0..usize::from(v.motor_count))
        .map(|i| mean(w.clone().map(|k| f64::from(v.motors[k][i]))))
        .collect()
}

/// The thrust the measured outputs and voltage imply on the true curve,
/// over the mass: `T_max/n (V/V_ref)^p sum_i c(x_i) / m`, per sample.
fn implied_specific_force(f: &Flight, t: &VerticalTruth, k: usize) -> f64 {
    let v = f.vertical.as_ref().unwrap();
    let c = &t.true_curve;
    let thrust: f64 = (0..usize::from(v.motor_count))
        .map(|i| t.motor_max_n[i] * c.thrust_fraction(f64::from(v.motors[k][i])))
        .sum();
    thrust * c.voltage_factor(f64::from(v.voltage_v[k])) / f.true_mass[k]
}

/// GIVEN the paper flight at constant mass WHEN simulated with the
/// vertical channel THEN the controller holds the 5 m altitude within a
/// few centimetres throughout the manoeuvres.
#[test]
fn hover_holds_altitude_within_a_few_centimetres() {
    let (_, t) = run(&scenario(55.0, 3));
    let worst = t
        .altitude_m
        .iter()
        .map(|z| (z - 5.0).abs())
        .fold(0.0, f64::max);
    let rms = mean(t.altitude_m.iter().map(|z| (z - 5.0).powi(2))).sqrt();
    assert!(worst < 0.1, "worst altitude error {worst} m");
    assert!(rms < 0.04, "rms altitude error {rms} m");
}

/// GIVEN a +28 % payload at 25 s WHEN simulated THEN the vehicle sinks a
/// little, the integrator brings it back within 4 s, and the motor
/// outputs rise by what the curve says for 28 % more thrust.
#[test]
fn a_payload_is_recovered_and_the_outputs_rise_as_the_curve_says() {
    let (f, t) = run(&with_payload(5));
    let sink = window(25.0, 29.0)
        .map(|k| 5.0 - t.altitude_m[k])
        .fold(0.0, f64::max);
    assert!((0.05..0.4).contains(&sink), "sinks {sink} m");
    let after = mean(window(29.0, 30.0).map(|k| t.altitude_m[k]));
    assert!((after - 5.0).abs() < 0.04, "at 29-30 s: {after} m");
    // the thrust the outputs give on the true curve, against the weight
    let before = window(15.0, 25.0);
    let later = window(35.0, 50.0);
    let c = &t.true_curve;
    let thrust_share = |w: std::ops::Range<usize>| {
        let v = f.vertical.as_ref().unwrap();
        mean(w.map(|k| {
            (0..4)
                .map(|i| c.thrust_fraction(f64::from(v.motors[k][i])))
                .sum::<f64>()
                * c.voltage_factor(f64::from(v.voltage_v[k]))
        }))
    };
    let rise = thrust_share(later.clone()) / thrust_share(before.clone());
    assert!(
        (rise - 0.582 / 0.455).abs() < 0.01,
        "thrust at the outputs rises by {rise}"
    );
    let x0 = mean(mean_outputs(&f, before).into_iter());
    let x1 = mean(mean_outputs(&f, later).into_iter());
    let expected = t.hover_end.mean_output - t.hover_start.mean_output;
    assert!(
        (x1 - x0 - expected).abs() < 0.006,
        "outputs {x0} -> {x1}, the curve says +{expected}"
    );
    assert!(expected > 0.05, "{expected}");
}

/// GIVEN a 10-minute flight with climbs WHEN simulated THEN the battery
/// sags about 1.5 V, and the hover estimate rises with it.
#[test]
fn the_battery_sags_about_one_and_a_half_volts_in_ten_minutes() {
    let mut s = scenario(600.0, 7);
    s.vertical.as_mut().unwrap().profile.climbs = true;
    let (f, t) = run(&s);
    let v = f.vertical.as_ref().unwrap();
    let volts = |w: std::ops::Range<usize>| mean(w.map(|k| f64::from(v.voltage_v[k])));
    let sag = volts(window(0.0, 10.0)) - volts(window(590.0, 600.0));
    assert!((1.2..1.8).contains(&sag), "sags {sag} V");
    let amps = mean(v.current_a.iter().map(|a| f64::from(*a)));
    assert!((3.0..5.0).contains(&amps), "mean current {amps} A");
    let top = t.altitude_m.iter().copied().fold(f64::MIN, f64::max);
    assert!((7.0..10.5).contains(&top), "climbs to {top} m");
    let (h0, h1) = (t.hover_estimate[0], *t.hover_estimate.last().unwrap());
    assert!(h1 > h0 * 1.05, "hover estimate {h0} -> {h1}");
}

/// GIVEN motor 2 of the quad losing 40 % of its thrust at 25 s WHEN
/// simulated THEN its output rises (to the thrust of the others: a quad
/// holds its attitude only with equal thrusts), the others come back,
/// the collective rises, and the mass stays.
#[test]
fn a_thrust_loss_raises_that_motor_and_the_collective_not_the_mass() {
    let mut s = scenario(55.0, 9);
    s.vertical.as_mut().unwrap().thrust_loss = Some(ThrustLoss {
        at_s: 25.0,
        motor: 1,
        fraction: 0.4,
    });
    let (f, t) = run(&s);
    assert!(f.true_mass.iter().all(|m| *m == 0.455));
    let before = mean_outputs(&f, window(15.0, 25.0));
    let after = mean_outputs(&f, window(32.0, 50.0));
    assert!(after[1] > before[1] + 0.1, "{before:?} -> {after:?}");
    for i in [0, 2, 3] {
        assert!(
            (after[i] - before[i]).abs() < 0.01,
            "motor {i}: {before:?} -> {after:?}"
        );
    }
    let c = &t.true_curve;
    let ratio = c.thrust_fraction(after[1]) / c.thrust_fraction(after[0]);
    assert!(
        (ratio - 1.0 / 0.6).abs() < 0.03,
        "thrust fraction ratio {ratio}"
    );
    let u0 = mean(window(15.0, 25.0).map(|k| t.collective[k]));
    let u1 = mean(window(32.0, 50.0).map(|k| t.collective[k]));
    assert!(u1 > u0 * 1.1, "collective {u0} -> {u1}");
    let sink = window(25.0, 30.0)
        .map(|k| 5.0 - t.altitude_m[k])
        .fold(0.0, f64::max);
    assert!(sink < 0.3, "sinks {sink} m");
}

/// GIVEN the model not broken WHEN simulated THEN the measured body-z
/// specific force averages to the thrust the outputs and the measured
/// voltage imply over the mass (`T/m`, closed form), and its vertical
/// component to g.
#[test]
fn the_specific_force_averages_to_thrust_over_mass() {
    let mut s = scenario(55.0, 11);
    s.pitch = true;
    let (f, t) = run(&s);
    let v = f.vertical.as_ref().unwrap();
    let w = window(5.0, 50.0);
    let measured = mean(w.clone().map(|k| v.specific_force[k]));
    let implied = mean(w.clone().map(|k| implied_specific_force(&f, &t, k)));
    assert!(
        (measured / implied - 1.0).abs() < 0.003,
        "measured {measured}, implied {implied}"
    );
    let tilt = |k: usize| f.roll_angle[k].cos() * f.pitch_angle.as_ref().unwrap()[k].cos();
    let vertical = mean(w.map(|k| v.specific_force[k] * tilt(k)));
    assert!((vertical / G - 1.0).abs() < 0.003, "{vertical}");
}

/// The reported curve's specific force (module docs of the simulator's
/// vertical channel, with the reported curve and an even split of the
/// nominal thrust) over the measured one, over a window.
fn reported_over_measured(f: &Flight, w: std::ops::Range<usize>) -> f64 {
    let v = f.vertical.as_ref().unwrap();
    let reported = ThrustCurve::ARDUPILOT_DEFAULT;
    let max_n = VerticalScenario::quad(0.455).max_thrust_n / 4.0;
    let naive = mean(w.clone().map(|k| {
        (0..4)
            .map(|i| max_n * reported.thrust_fraction(f64::from(v.motors[k][i])))
            .sum::<f64>()
            * reported.voltage_factor(f64::from(v.voltage_v[k]))
            / f.true_mass[k]
    }));
    naive / mean(w.map(|k| v.specific_force[k]))
}

/// GIVEN the mismatch vehicle WHEN simulated THEN the true curve is not
/// the reported one, the motors differ, the vibration shows in the
/// specific force, and the reported curve's thrust per command is off by
/// a different share before and after a payload (the curve's shape is
/// wrong), where on the clean vehicle it is exact.
#[test]
fn the_mismatch_breaks_the_vertical_model() {
    let clean = with_payload(13);
    let mut broken = clean.clone();
    broken.mismatch = Mismatch::test_vehicle();
    let (fc, tc) = run(&clean);
    let (fb, tb) = run(&broken);
    assert_eq!(tc.true_curve, ThrustCurve::ARDUPILOT_DEFAULT);
    assert!((tb.true_curve.expo - 0.55).abs() < 1e-12);
    let spread = tb.motor_max_n.iter().copied().fold(0.0, f64::max)
        / tb.motor_max_n.iter().copied().fold(f64::MAX, f64::min);
    assert!(spread > 1.01, "{:?}", tb.motor_max_n);
    let w = window(5.0, 24.0);
    let var = |f: &Flight| {
        let fz = &f.vertical.as_ref().unwrap().specific_force;
        let m = mean(w.clone().map(|k| fz[k]));
        mean(w.clone().map(|k| (fz[k] - m).powi(2)))
    };
    let extra = var(&fb) - var(&fc);
    // a 1.5 m/s^2 sinusoid adds 1.125 (m/s^2)^2
    assert!((0.9..1.4).contains(&extra), "extra variance {extra}");
    let shift = |f: &Flight| {
        reported_over_measured(f, window(35.0, 50.0)) / reported_over_measured(f, window(5.0, 24.0))
    };
    let (sc, sb) = (shift(&fc), shift(&fb));
    assert!((sc - 1.0).abs() < 0.004, "clean: {sc}");
    assert!((sb - 1.0).abs() > 0.01, "broken: {sb}");
}

/// GIVEN any flight WHEN simulated with the vertical channel and without
/// THEN its lateral series are identical, and the vertical is
/// deterministic per seed.
#[test]
fn the_vertical_channel_leaves_the_lateral_axes_alone() {
    let mut off = Scenario::paper(0.455, 17).with_duration(30.0);
    off.pitch = true;
    off.mismatch = Mismatch::test_vehicle();
    off.payload = Some(PayloadStep {
        at_s: 12.0,
        kg: 0.055,
    });
    let mut on = off.clone();
    on.vertical = Some(VerticalScenario::quad(0.455));
    let a = simulate(&off);
    let b = simulate(&on);
    assert!(a.vertical.is_none() && b.vertical.is_some());
    assert_eq!(
        Flight {
            vertical: None,
            ..b.clone()
        },
        a
    );
    assert_eq!(simulate(&on), b);
    let mut other = on.clone();
    other.seed = 18;
    assert_ne!(
        simulate(&other).vertical.unwrap().specific_force,
        b.vertical.unwrap().specific_force
    );
}

/// GIVEN a hexacopter and an octocopter WHEN simulated THEN every motor
/// is driven, they share the load and the altitude holds.
#[test]
fn six_and_eight_motors_share_the_load() {
    for frame in [Frame::Hexa, Frame::Octo] {
        let mut s = scenario(30.0, 19);
        s.vertical.as_mut().unwrap().frame = frame;
        let (f, t) = run(&s);
        let n = frame.motor_count();
        assert_eq!(usize::from(f.vertical.as_ref().unwrap().motor_count), n);
        let x = mean_outputs(&f, window(5.0, 25.0));
        assert_eq!(x.len(), n);
        let spread = x.iter().copied().fold(0.0, f64::max) - x.iter().copied().fold(1.0, f64::min);
        assert!(x[0] > 0.3 && spread < 0.01, "{frame:?}: {x:?}");
        let worst = t
            .altitude_m
            .iter()
            .map(|z| (z - 5.0).abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.1, "{frame:?}: {worst} m");
    }
}

fn massest(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_massest"))
        .args(args)
        .output()
        .expect("run massest")
}

/// The truth sidecar of `massest simulate` at `out`.
fn sidecar(out: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(format!("{}.json", out.display())).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// GIVEN `massest simulate` WHEN run with a thrust loss, with
/// `--no-thrust` and with flags that contradict each other THEN the
/// sidecar states the vertical truth (or none), and the contradictions
/// are usage errors.
#[test]
fn simulate_states_the_vertical_truth_and_checks_its_flags() {
    let dir = std::env::temp_dir().join(format!("massest-vsim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("loss.tlog");
    let o = out.to_str().unwrap();
    let common = [
        "simulate",
        "--mass",
        "0.455",
        "--duration",
        "20",
        "--out",
        o,
    ];
    let r = massest(
        &[
            &common[..],
            &["--thrust-loss-at", "10", "--thrust-loss-motor", "3"],
        ]
        .concat(),
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let truth = sidecar(&out);
    let v = &truth["vertical"];
    assert_eq!(v["motors"], 4);
    assert_eq!(v["thrust_loss"]["motor"], 3);
    assert_eq!(v["thrust_loss"]["fraction"], 0.4);
    let hover = v["hover_start"]["mean_output"].as_f64().unwrap();
    assert!((0.4..0.8).contains(&hover), "{v}");
    assert!(
        v["hover_end"]["collective"].as_f64().unwrap()
            > v["hover_start"]["collective"].as_f64().unwrap()
    );
    assert_eq!(v["true_curve"]["expo"], 0.65);

    let r = massest(&[&common[..], &["--no-thrust"]].concat());
    assert!(r.status.success());
    assert!(sidecar(&out)["vertical"].is_null());

    for bad in [
        &["--no-thrust", "--climbs"][..],
        &["--thrust-loss-at", "30"],
        &["--thrust-loss-at", "5", "--thrust-loss-frac", "1.5"],
        &["--thrust-loss-at", "5", "--thrust-loss-motor", "5"],
        &["--motors", "5"],
        &["--payload-at", "5", "--payload-kg", "0.5"],
    ] {
        let r = massest(&[&common[..], bad].concat());
        assert_eq!(r.status.code(), Some(2), "{bad:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
