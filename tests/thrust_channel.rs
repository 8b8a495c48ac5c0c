//! The thrust channel end to end on a small synthetic vertical channel of
//! its own (not the project's simulator, so that the estimator is tested
//! against physics it was not written with): hover with climbs and
//! descents under an altitude controller with an integrator, battery
//! compensation and attitude balancing; motor lag, a battery that sags
//! 1.5 V over 10 minutes plus its sag under load, inflow on climbs,
//! vertical drag, gusts, vibration that aliases, motors that differ, and a
//! curve and voltage law that are not the assumed ones. Fixed seeds.

use massest::estimate::thrust::tracker::ThrustOutput;
use massest::estimate::thrust::{ThrustCalibration, ThrustConfig, ThrustTracker};
use massest::sample::{AxisSample, FlightSample, MAX_MOTORS, ThrustSource, VerticalSample};
use massest::thrust_curve::ThrustCurve;
use massest::units::G0;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// The vehicle's mass, kg (the paper's).
const MASS: f64 = 0.455;
/// Physics step, s.
const DT: f64 = 0.001;

/// What the synthetic flight does.
#[derive(Debug, Clone, Copy)]
struct Flight {
    seed: u64,
    rate_hz: f64,
    duration_s: f64,
    /// Payload picked up (kg) at a time, s.
    payload: Option<(f64, f64)>,
    /// Motor 0 keeps this share of its thrust from a time, s.
    motor_loss: Option<(f64, f64)>,
    /// The true curve (the assumed one is ArduPilot's default).
    curve: ThrustCurve,
    /// Battery sag over the flight, V.
    sag_v: f64,
    /// Climbs and descents.
    manoeuvres: bool,
}

impl Flight {
    fn calm(seed: u64) -> Self {
        Self {
            seed,
            rate_hz: 200.0,
            duration_s: 90.0,
            payload: None,
            motor_loss: None,
            curve: ThrustCurve {
                expo: 0.5,
                spin_min: 0.12,
                spin_max: 0.95,
                voltage_exponent: 1.3,
                voltage_ref_v: 16.8,
            },
            sag_v: 0.25,
            manoeuvres: true,
        }
    }
}

/// The altitude reference: hover, with a 3 m climb or descent at 0.5 m/s
/// starting every 15 s.
fn altitude_ref(t: f64, on: bool) -> (f64, f64) {
    if !on {
        return (0.0, 0.0);
    }
    let k = (t / 15.0).floor();
    let phase = t - k * 15.0;
    let (base, dir) = if (k as i64) % 2 == 0 {
        (0.0, 1.0)
    } else {
        (3.0, -1.0)
    };
    if phase < 6.0 {
        (base + dir * 0.5 * phase, 0.5 * dir)
    } else {
        (base + dir * 3.0, 0.0)
    }
}

/// The flight's samples at the IMU rate.
fn fly(f: &Flight) -> Vec<FlightSample> {
    let mut rng = ChaCha8Rng::seed_from_u64(f.seed);
    let n01 = Normal::new(0.0, 1.0).unwrap();
    let assumed = ThrustCurve::ARDUPILOT_DEFAULT;
    let t_max_ref = 3.4; // N per motor at 16.8 V
    let spread: Vec<f64> = (0..4).map(|_| 1.0 + 0.03 * n01.sample(&mut rng)).collect();
    let (wn, zeta, ki) = (1.2, 0.8, 0.3);
    let (mut h, mut v, mut integ) = (0.0f64, 0.0f64, 0.0f64);
    let mut thrust = [MASS * G0 / 4.0; 4];
    let mut balance = [1.0f64; 4];
    let mut att = [0.0f64; 4];
    let mut gust = 0.0f64;
    let mut v_filt = 16.6f64;
    let c_hover0 = assumed.thrust_fraction(assumed.output_for(0.33));
    let vib_phase: f64 = n01.sample(&mut rng);
    let steps = (f.duration_s / DT).round() as usize;
    let every = (1.0 / (f.rate_hz * DT)).round().max(1.0) as usize;
    let mut out = Vec::with_capacity(steps / every + 1);
    let mut x = [0.0f64; 4];
    for k in 0..steps {
        let t = k as f64 * DT;
        let m = MASS + f.payload.filter(|p| t >= p.1).map_or(0.0, |p| p.0);
        let total: f64 = thrust.iter().sum();
        // battery: open-circuit sag over the flight, sag under load
        let current = 1.2 * total.powf(1.5) / 4.0;
        let volt = 16.6 - f.sag_v * t / f.duration_s.max(1.0) - 0.04 * current;
        v_filt += (volt - v_filt) * DT / 0.5;
        // altitude controller with an integrator, ArduPilot-style battery compensation
        let (h_ref, v_ref) = altitude_ref(t, f.manoeuvres);
        let e = h_ref - h;
        integ += ki * e * DT;
        let a_cmd = (wn * wn * e + 2.0 * zeta * wn * (v_ref - v) + integ).clamp(-2.5, 2.5);
        let c_des = c_hover0 * (1.0 + a_cmd / G0) / (v_filt / 16.8);
        // attitude: the balance integrators equalise the motors' thrusts;
        // manoeuvring activity is a zero-sum perturbation
        let mean_t = total / 4.0;
        for i in 0..4 {
            balance[i] += (mean_t / thrust[i].max(1e-3) - 1.0) * balance[i] * DT / 0.4;
            att[i] += -att[i] * DT / 0.2 + 0.02 * (2.0 * DT / 0.2).sqrt() * n01.sample(&mut rng);
        }
        let att_mean = att.iter().sum::<f64>() / 4.0;
        for i in 0..4 {
            let c = (c_des * balance[i] * (1.0 + att[i] - att_mean)).clamp(0.0, 1.0);
            x[i] = assumed.output_for(c);
        }
        // motors: the true curve and voltage law, spread, lag, inflow, a loss
        for i in 0..4 {
            let loss = if i == 0 {
                f.motor_loss.filter(|l| t >= l.1).map_or(1.0, |l| l.0)
            } else {
                1.0
            };
            let target = t_max_ref
                * spread[i]
                * loss
                * f.curve.voltage_factor(volt)
                * f.curve.thrust_fraction(x[i])
                * (1.0 - 0.03 * v);
            thrust[i] += (target - thrust[i]) * DT / 0.03;
        }
        gust += -gust * DT / 2.0 + 0.01 * m * G0 * (2.0 * DT / 2.0).sqrt() * n01.sample(&mut rng);
        let drag = -0.05 * v;
        let force = thrust.iter().sum::<f64>() + drag + gust;
        v += (force / m - G0) * DT;
        h += v * DT;
        if k % every == 0 {
            let vib = 1.0 * (2.0 * std::f64::consts::PI * 147.0 * t + vib_phase).sin()
                + 0.5 * n01.sample(&mut rng);
            let mut motors = [0.0f32; MAX_MOTORS];
            for (o, xi) in motors.iter_mut().zip(&x) {
                *o = *xi as f32;
            }
            let axis = AxisSample {
                gyro: 0.05 * n01.sample(&mut rng),
                accel: 0.0,
                reference: 0.0,
            };
            out.push(FlightSample {
                t_s: t,
                sensor_s: t,
                period_s: every as f64 * DT,
                axes: [axis, axis],
                new_segment: k == 0,
                fill: None,
                vertical: Some(VerticalSample {
                    specific_force: force / m + vib,
                    motors,
                    motor_count: 4,
                    source: ThrustSource::Motors,
                    voltage_v: Some((volt + 0.02 * n01.sample(&mut rng)) as f32),
                    current_a: Some(current as f32),
                    climb_m_s: None,
                }),
            });
        }
    }
    out
}

fn run(samples: &[FlightSample], tracker: &mut ThrustTracker) -> Vec<ThrustOutput> {
    samples.iter().filter_map(|s| tracker.push(s)).collect()
}

fn track(f: &Flight) -> Vec<ThrustOutput> {
    let mut t = ThrustTracker::new(ThrustConfig::default()).unwrap();
    run(&fly(f), &mut t)
}

/// The first decided change in `y` after `from_s`, as (decision time, output).
fn first_change(outs: &[ThrustOutput], from_s: f64) -> Option<(f64, &ThrustOutput)> {
    outs.iter()
        .find(|o| o.block.end_s > from_s && o.change.is_some())
        .map(|o| (o.block.end_s, o))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The pick-up of the detection tests, a share of the mass: above the
/// smallest change the test decides (`min_change`, 0.08 in `ln m`: the
/// model's excursions on the real flights' manoeuvres reach 7 %), as the
/// +55 g (+12 %) of issue 18's benchmark is.
const PICK_UP: f64 = 0.2;

/// Decision delays (s) and sizes (relative, at 2 s after the decision)
/// of a +20 % pick-up at 45 s over `seeds`, at `rate_hz`.
fn step_runs(seeds: std::ops::Range<u64>, rate_hz: f64) -> (Vec<f64>, Vec<f64>) {
    let (mut delays, mut sizes) = (Vec::new(), Vec::new());
    for seed in seeds {
        let mut f = Flight::calm(seed);
        f.rate_hz = rate_hz;
        f.payload = Some((PICK_UP * MASS, 45.0));
        let outs = track(&f);
        let Some((t, _)) = first_change(&outs, 44.0) else {
            delays.push(f64::INFINITY);
            continue;
        };
        delays.push(t - 45.0);
        if let Some(g) = outs
            .iter()
            .find(|o| o.block.end_s >= t + 2.0)
            .and_then(|o| o.since_change)
        {
            sizes.push(g.mean.exp() - 1.0);
        }
    }
    (delays, sizes)
}

#[test]
fn a_twenty_percent_pick_up_is_decided_within_two_seconds_and_sized() {
    // GIVEN 20 flights with a +20 % payload at 45 s, climbs and descents,
    // the curve and voltage law not the assumed ones
    let (delays, sizes) = step_runs(0..20, 200.0);
    let within = delays.iter().filter(|d| **d <= 2.0).count();
    let med = median(delays.clone());
    let errs: Vec<f64> = sizes.iter().map(|s| (s - PICK_UP).abs()).collect();
    let size_ok = errs.iter().filter(|e| **e <= 0.03).count();
    eprintln!("+20 %: {within}/20 within 2 s, median {med:.1} s, delays {delays:?}");
    eprintln!(
        "sizes {sizes:?}, {size_ok}/{} within 3 % of the mass",
        sizes.len()
    );
    // THEN most are decided within 2 s, and sized within 3 % of the mass
    assert!(within >= 16, "{delays:?}");
    assert!(med <= 2.0);
    assert!(size_ok * 4 >= sizes.len() * 3, "{sizes:?}");
    // and no decision before the pick-up
    for seed in 0..20 {
        let mut f = Flight::calm(seed);
        f.payload = Some((PICK_UP * MASS, 45.0));
        let outs = track(&f);
        assert!(
            first_change(&outs, 0.0).is_none_or(|(t, _)| t >= 45.0),
            "{seed}"
        );
    }
}

#[test]
fn any_sample_rate_from_20_to_1000_hz() {
    for rate in [20.0, 50.0, 1000.0] {
        // GIVEN the pick-up at another IMU rate
        let (delays, _) = step_runs(0..4, rate);
        eprintln!("{rate} Hz: delays {delays:?}");
        // THEN it is decided within 10 s in 3 of 4 (measured: 3 to 7.5 s at
        // 20 Hz; at 50 Hz the 147 Hz vibration aliases to 3 Hz, 10 % of
        // f_z, and one flight of 4 is not decided)
        let decided = delays.iter().filter(|d| **d <= 10.0).count();
        assert!(decided >= 3, "{rate}: {delays:?}");
    }
}

#[test]
fn unchanged_flights_raise_no_change_and_stay_flat_within_their_sd() {
    // GIVEN 50 unchanged 90 s flights
    let (mut alarms, mut z) = (0usize, Vec::new());
    for seed in 100..150 {
        let outs = track(&Flight::calm(seed));
        alarms += outs.iter().filter(|o| o.change.is_some()).count();
        alarms += outs.iter().filter(|o| o.imbalance_change).count();
        // the track's last block against the segment's start
        let last = outs.last().unwrap();
        let r = last.relative_mass.unwrap();
        z.push((r.mean - 1.0) / r.sd());
    }
    let n = z.len() as f64;
    let spread = (z.iter().map(|v| v * v).sum::<f64>() / n).sqrt();
    eprintln!(
        "50 x 90 s unchanged: {alarms} changes ({:.2} h); error/sd rms {spread:.2}",
        50.0 * 90.0 / 3600.0
    );
    // THEN at most one change (measured: 1 in 1.25 h, a climb's inflow;
    // the configured rate is 0.01 per hour), and the track's error is
    // about its sd
    assert!(alarms <= 1, "{alarms}");
    assert!(spread > 0.6 && spread < 1.4, "{spread}");
    assert!(z.iter().all(|v| v.abs() < 4.0), "{z:?}");
}

#[test]
fn ten_minute_flights_with_a_sagging_battery_raise_nothing() {
    // GIVEN 3 unchanged 10-minute flights, the battery sagging 1.5 V
    for seed in 200..203 {
        let mut f = Flight::calm(seed);
        f.duration_s = 600.0;
        f.sag_v = 1.5;
        let outs = track(&f);
        let changes = outs
            .iter()
            .filter(|o| o.change.is_some() || o.imbalance_change)
            .count();
        let last = outs.last().unwrap();
        let r = last.relative_mass.unwrap();
        eprintln!(
            "10 min seed {seed}: {changes} changes, p {:.2}, track {:.4} +- {:.4}",
            last.params.exponent,
            r.mean,
            r.sd()
        );
        // THEN no change, and the track ends within 3 sd of 1
        assert_eq!(changes, 0, "{seed}");
        assert!((r.mean - 1.0).abs() < 3.0 * r.sd(), "{seed}: {r:?}");
    }
}

#[test]
fn a_motor_losing_40_percent_is_told_from_a_payload_by_the_imbalance() {
    let mut decided_y = 0;
    for seed in 0..10 {
        // GIVEN motor 0 keeping 60 % of its thrust from 45 s
        let mut f = Flight::calm(seed);
        f.motor_loss = Some((0.6, 45.0));
        let outs = track(&f);
        // THEN the imbalance is decided within 2 s, on motor 0
        let imb = outs
            .iter()
            .find(|o| o.block.end_s > 44.0 && o.imbalance_change)
            .expect("imbalance decided");
        let e = imb.imbalance.unwrap();
        assert!(imb.block.end_s - 45.0 <= 2.0, "{seed}: {}", imb.block.end_s);
        assert_eq!(e.motor, 0, "{seed}");
        // and 3 s later the evidence says motor 0 lost about 40 %, which
        // explains the step in y
        let later = outs
            .iter()
            .find(|o| o.block.end_s >= imb.block.end_s + 3.0)
            .unwrap();
        let since = later.imbalance_since.unwrap();
        assert_eq!(since.motor, 0);
        assert!((since.loss_fraction - 0.4).abs() < 0.1, "{since:?}");
        // where y's step is decided (its +15 % is near the smallest change
        // decided, 10 %), the loss explains it
        if let Some(dy) = later.since_change {
            eprintln!(
                "loss seed {seed}: L {:.3} explains {:.3}, y moved {:.3}",
                since.loss_fraction, since.explained_log_change, dy.mean
            );
            decided_y += 1;
            assert!(
                (since.explained_log_change - dy.mean).abs() < 0.06,
                "{since:?} {dy:?}"
            );
        }
        // and the same flight with a +20 % payload instead moves no motor's share
        let mut p = Flight::calm(seed);
        p.payload = Some((PICK_UP * MASS, 45.0));
        let outs = track(&p);
        assert!(outs.iter().all(|o| !o.imbalance_change), "{seed}");
        assert!(first_change(&outs, 44.0).is_some(), "{seed}");
    }
    eprintln!("loss: y's step decided in {decided_y} of 10");
    assert!(decided_y >= 5, "{decided_y}");
}

/// The absolute mass of a flight of `seed` carrying `extra` kg from
/// take-off by the calibration `cal`: `ln(m / truth)` and its stated sd.
fn absolute_error(cal: ThrustCalibration, seed: u64, extra: f64) -> (f64, f64) {
    let mut f = Flight::calm(seed);
    f.payload = Some((extra, 0.0));
    let mut t = ThrustTracker::with_calibration(ThrustConfig::default(), cal).unwrap();
    let outs = run(&fly(&f), &mut t);
    let m = outs.last().unwrap().absolute_mass.unwrap();
    ((m.mass / (MASS + extra)).ln(), m.sd() / m.mass)
}

#[test]
fn calibration_flights_make_the_track_absolute_within_its_stated_sd() {
    // GIVEN a calibration on three unchanged flights at the known mass
    // (each its own motors, gusts and battery)
    let one = |seed| {
        let mut t = ThrustTracker::new(ThrustConfig::default()).unwrap();
        run(&fly(&Flight::calm(seed)), &mut t);
        t.calibration(MASS).unwrap()
    };
    let cal = ThrustCalibration::combine(&[one(300), one(301), one(302)]).unwrap();
    assert_eq!(cal.flights, 3);
    // WHEN eight other flights carry 0 or 45 g from take-off
    let errors: Vec<(f64, f64)> = (0..8)
        .map(|k| absolute_error(cal, 310 + k, if k % 2 == 0 { 0.0 } else { 0.045 }))
        .collect();
    // THEN each absolute mass is the truth within 2.5 stated sd and 6 %,
    // and the errors' rms is under twice the stated sd (measured with the
    // flight-phase gate: errors -1.4 to -5.3 %, stated sd 3.0 %, rms z 1.08;
    // the errors share the calibration's own error, about -3 % here, as
    // every flight on one calibration does)
    let z: Vec<f64> = errors.iter().map(|(e, s)| e / s).collect();
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    eprintln!(
        "absolute errors (ln m, sd): {errors:?}, z rms {:.2}",
        rms(&z)
    );
    assert!(z.iter().all(|z| z.abs() < 2.5), "{errors:?}");
    assert!(errors.iter().all(|(e, _)| e.abs() < 0.06), "{errors:?}");
    assert!(rms(&z) < 2.0, "{z:?}");
}

#[test]
fn no_panic_on_nan_inf_or_nothing() {
    let mut t = ThrustTracker::new(ThrustConfig::default()).unwrap();
    let mut samples = fly(&Flight {
        duration_s: 20.0,
        ..Flight::calm(5)
    });
    for (k, s) in samples.iter_mut().enumerate() {
        let v = s.vertical.as_mut().unwrap();
        match k % 7 {
            0 => v.specific_force = f64::NAN,
            1 => v.motors[2] = f32::INFINITY,
            2 => v.voltage_v = Some(f32::NAN),
            3 => v.motor_count = 0,
            4 => s.sensor_s = f64::NAN,
            5 => v.motor_count = 200,
            _ => s.axes[0].gyro = f64::NEG_INFINITY,
        }
    }
    let outs = run(&samples, &mut t);
    assert!(outs.len() < 5);
    let c = t.gate_counts();
    assert!(c.non_finite > 0 && c.accepted < samples.len() as u64 / 2);
    // an empty flight and a flight without a vertical channel give nothing
    let mut t = ThrustTracker::new(ThrustConfig::default()).unwrap();
    assert!(run(&[], &mut t).is_empty());
    let mut bare = fly(&Flight {
        duration_s: 10.0,
        ..Flight::calm(6)
    });
    bare.iter_mut().for_each(|s| s.vertical = None);
    assert!(run(&bare, &mut t).is_empty());
    assert_eq!(t.gate_counts().no_vertical, bare.len() as u64);
}

/// The flight's samples with the battery's voltage taken out (a vehicle
/// that logs none).
fn without_voltage(samples: Vec<FlightSample>) -> Vec<FlightSample> {
    samples
        .into_iter()
        .map(|mut s| {
            if let Some(v) = s.vertical.as_mut() {
                v.voltage_v = None;
            }
            s
        })
        .collect()
}

#[test]
fn without_a_voltage_only_steps_beyond_the_unmodelled_sag_are_decided() {
    // GIVEN flights with a +20 % and a +40 % pick-up at 45 s, with and
    // without the battery's voltage in the samples
    let decided = |share: f64, voltage: bool| {
        (0..4)
            .filter(|seed| {
                let mut f = Flight::calm(*seed);
                f.payload = Some((share * MASS, 45.0));
                let samples = fly(&f);
                let samples = if voltage {
                    samples
                } else {
                    without_voltage(samples)
                };
                let mut t = ThrustTracker::new(ThrustConfig::default()).unwrap();
                first_change(&run(&samples, &mut t), 44.0).is_some()
            })
            .count()
    };
    let counts = [
        decided(PICK_UP, true),
        decided(PICK_UP, false),
        decided(0.4, false),
    ];
    eprintln!("decided of 4: +20 % with, without a voltage, +40 % without: {counts:?}");
    // THEN +20 % (0.18 in ln m) is decided with the voltage and not
    // without it (min_change_without_voltage 0.2), +40 % (0.34) without it
    assert_eq!(counts, [4, 0, 4]);
}
