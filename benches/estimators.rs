//! Speed of the estimation core: EKF update per sample, the IV over a
//! 55 s / 200 Hz dataset, a sliding-window re-solve (30 s, one axis), the
//! segment estimator's per-sample and per-second work (one axis, a 90 s
//! and a 600 s segment: the cap), one simulated dataset, and the thrust
//! channel's tracker over 60 s at 200 Hz (per sample: divide by 12000).
//! Results and machine in docs/results.md.

use criterion::{Criterion, criterion_group, criterion_main};
use massest::estimate::ekf::{Ekf, EkfConfig};
use massest::estimate::iv::{self, IvOptions};
use massest::estimate::ls;
use massest::estimate::segments::SegmentTracker;
use massest::estimate::thrust::{ThrustConfig, ThrustTracker};
use massest::sample::{
    AxisSample, AxisSeries, FlightSample, MAX_MOTORS, ThrustSource, VerticalSample,
};
use massest::sim::{Scenario, simulate};
use std::hint::black_box;

/// A one-axis tracker fed a whole flight (the segment cap is 600 s).
fn tracker_after(f: &AxisSeries, ts: f64) -> SegmentTracker {
    let cfg = massest::settings::pipeline(&massest::settings::defaults()).segments(ts);
    let mut t = SegmentTracker::new(cfg, 1).expect("valid settings");
    for k in 0..f.len() {
        let s = sample(f, k);
        if t.push(k as f64 * ts, &[s]) {
            let r = t.ratios();
            t.learn(&r, true);
        }
    }
    t
}

fn sample(f: &AxisSeries, k: usize) -> AxisSample {
    AxisSample {
        gyro: f.gyro[k],
        accel: f.accel[k],
        reference: f.reference[k],
    }
}

fn segments(c: &mut Criterion) {
    let mut g = c.benchmark_group("segments");
    for secs in [90.0, 600.0] {
        let s = Scenario::paper(0.510, 2).with_duration(secs);
        let f = simulate(&s);
        let t = tracker_after(&f.roll, s.ts);
        g.bench_function(format!("per_second_solve_and_scan_{secs:.0}s"), |b| {
            b.iter(|| {
                let r = t.ratios();
                black_box(t.candidate(black_box(&r)))
            })
        });
    }
    let s = Scenario::paper(0.510, 3).with_duration(120.0);
    let f = simulate(&s);
    g.bench_function("per_sample_push_after_120s", |b| {
        let mut t = tracker_after(&f.roll, s.ts);
        let mut k = 0;
        b.iter(|| {
            k = (k + 1) % f.roll.len();
            black_box(t.push(k as f64, black_box(&[sample(&f.roll, k)])))
        })
    });
    g.finish();
}

fn benches(c: &mut Criterion) {
    let s = Scenario::paper(0.510, 1);
    let f = simulate(&s);
    let mut g = c.benchmark_group("estimators");
    g.bench_function("ekf_update_per_sample", |b| {
        let mut ekf = Ekf::new(EkfConfig::paper(s.ts), 0.7);
        let mut k = 0;
        b.iter(|| {
            k = (k + 1) % f.roll.len();
            black_box(ekf.update(black_box(f.roll.gyro[k]), black_box(f.roll.accel[k])))
        })
    });
    g.bench_function("ls_55s_200hz", |b| {
        b.iter(|| ls::estimate(black_box(&f.roll.view()), s.ts))
    });
    g.bench_function("iv_paper_55s_200hz", |b| {
        b.iter(|| iv::estimate(black_box(&f.roll.view()), s.ts, &IvOptions::paper()))
    });
    g.bench_function("ivb_55s_200hz", |b| {
        b.iter(|| iv::estimate(black_box(&f.roll.view()), s.ts, &IvOptions::bias_robust()))
    });
    g.bench_function("ivb_sliding_resolve_30s", |b| {
        // the pipeline's once-a-second work on one axis: the last 30 s window
        let n = f.roll.len();
        b.iter(|| {
            iv::estimate(
                black_box(&f.roll.window(n - 6000, n)),
                s.ts,
                &IvOptions::bias_robust(),
            )
        })
    });
    g.sample_size(20);
    g.bench_function("simulate_55s_one_axis", |b| {
        b.iter(|| simulate(black_box(&s)))
    });
    g.finish();
}

/// 60 s of a hovering quad's flight samples at 200 Hz, with a slow
/// climb-like swing of the command and the specific force.
fn vertical_flight() -> Vec<FlightSample> {
    let axis = AxisSample {
        gyro: 0.0,
        accel: 0.0,
        reference: 0.0,
    };
    (0..12_000)
        .map(|k| {
            let t = k as f64 * 0.005;
            let swing = 0.05 * (0.4 * t).sin();
            let mut motors = [0.0f32; MAX_MOTORS];
            for (i, m) in motors.iter_mut().take(4).enumerate() {
                *m = (0.5 + swing + 0.01 * ((t * 7.0 + i as f64).sin())) as f32;
            }
            FlightSample {
                t_s: t,
                sensor_s: t,
                period_s: 0.005,
                axes: [axis, axis],
                new_segment: k == 0,
                fill: None,
                vertical: Some(VerticalSample {
                    specific_force: 9.81 * (1.0 + 2.0 * swing) + 0.3 * (t * 900.0).sin(),
                    motors,
                    motor_count: 4,
                    source: ThrustSource::Motors,
                    voltage_v: Some(16.0 - 0.001 * t as f32),
                    current_a: Some(5.0),
                    climb_m_s: Some(0.0),
                }),
            }
        })
        .collect()
}

fn thrust(c: &mut Criterion) {
    let mut g = c.benchmark_group("thrust");
    let flight = vertical_flight();
    g.sample_size(20);
    g.bench_function("tracker_60s_200hz", |b| {
        b.iter(|| {
            let mut t = ThrustTracker::new(ThrustConfig::default()).expect("valid settings");
            black_box(flight.iter().filter_map(|s| t.push(s)).count())
        })
    });
    g.finish();
}

criterion_group!(all, benches, segments, thrust);
criterion_main!(all);
