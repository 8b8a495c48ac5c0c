//! `cargo run --release --example land_trace -- [--kind NAME] [--calibrations C]`:
//! where a false LAND NOW on an unchanged vehicle comes from. The flights
//! of one `null_rate` kind (same seeds, same ten calibrations), and per
//! calibration: its drag law against the simulator's, its error at the
//! flights' mean ratio against its stated sd, the flights' mass errors
//! against their stated sd, and the LAND NOW flights. Then, over
//! `--calibrations` fresh calibrations, the spread of each axis's
//! calibration error against the stated one and the correlation of the
//! two axes' errors (the fused mass treats them as independent). A test
//! tool, not part of the shipped binary.

#[allow(dead_code)]
#[path = "common/flights.rs"]
mod flights;

use clap::Parser;
use flights::{Kind, NULL_KINDS, config};
use massest::calibrate::{CalibrateConfig, Capture, from_ratios};
use massest::detect::Severity;
use massest::drag_law::DragLaw;
use massest::estimate::fuse::Gaussian;
use massest::pipeline::Pipeline;
use massest::sample::{AxisSample, AxisSeries};
use massest::settings;
use massest::sim::simulate;
use rayon::prelude::*;

#[derive(Debug, Parser)]
struct Args {
    /// Index of the kind in null_rate's table (7: mismatch, both, 600 s).
    #[arg(long, default_value_t = 7)]
    kind: u64,
    /// Flights (null_rate's count for 200 h).
    #[arg(long, default_value_t = 150)]
    flights: u64,
    /// Fresh calibrations for the spread of the calibration error.
    #[arg(long, default_value_t = 60)]
    calibrations: u64,
    /// First seed, as null_rate's.
    #[arg(long, default_value_t = 300_000)]
    seed: u64,
}

struct Traced {
    /// First LAND NOW: time, published mass, its sd.
    land: Option<[f64; 3]>,
    /// Final per-axis ratio and its variance.
    ratio: Vec<Option<Gaussian>>,
    /// Final published mass and sd.
    mass: Option<(f64, f64)>,
}

fn trace(k: &Kind, seed: u64, laws: &[DragLaw]) -> Traced {
    let f = simulate(&k.scenario(k.mass, k.seconds, seed));
    let axes = if f.pitch.is_some() { 2 } else { 1 };
    let mut pipe = Pipeline::new(config(), f.ts, axes, Some(laws.to_vec())).expect("a pipeline");
    let sample = |a: &AxisSeries, i: usize| AxisSample {
        gyro: a.gyro[i],
        accel: a.accel[i],
        reference: a.reference[i],
    };
    let mut out = Traced {
        land: None,
        ratio: vec![],
        mass: None,
    };
    for i in 0..f.roll.len() {
        let mut s = vec![sample(&f.roll, i)];
        s.extend(f.pitch.as_ref().map(|p| sample(p, i)));
        if let Some(o) = pipe.push(i as f64 * f.ts, &s) {
            if out.land.is_none() && o.alerts.iter().any(|a| a.severity == Severity::Critical) {
                out.land = o.mass.map(|m| [o.t_s, m.mass, m.sd()]);
            }
            out.ratio = o.ratio.clone();
            out.mass = o.mass.map(|m| (m.mass, m.sd()));
        }
    }
    out
}

fn main() {
    let args = Args::parse();
    let k = NULL_KINDS[args.kind as usize];
    let base = args.seed + 1_000_000 * args.kind;
    let truth = k.scenario(k.mass, 1.0, 0);
    println!(
        "{}: true mass {} kg, true gamma {}",
        k.name, k.mass, truth.gamma
    );
    let cal_seed = |c: u64| base + 900_000 + 10 * c;
    let laws: Vec<Vec<DragLaw>> = (0..10)
        .into_par_iter()
        .map(|c| k.calibrated_laws(cal_seed(c)))
        .collect();
    let flights: Vec<Traced> = (0..args.flights)
        .into_par_iter()
        .map(|i| trace(&k, base + i, &laws[(i % 10) as usize]))
        .collect();
    let axes = laws[0].len();
    // the flights' mean ratio per axis: what a calibration should map to k.mass
    let abar: Vec<f64> = (0..axes)
        .map(|x| {
            let v: Vec<f64> = flights
                .iter()
                .filter_map(|t| t.ratio.get(x).copied().flatten().map(|r| r.mean))
                .collect();
            v.iter().sum::<f64>() / v.len() as f64
        })
        .collect();
    println!(
        "flights' mean ratio per axis {:?} 1/s; simulator's lambda/m {:.4} 1/s",
        abar,
        truth.ratio_for(k.mass)
    );
    println!(
        "{:>3} {:>4} {:>8} {:>7} {:>7} {:>7} {:>9} {:>8} {:>8} {:>8} {:>8} {:>5}",
        "cal",
        "axis",
        "dlnlam%",
        "sd%",
        "gamma",
        "sd",
        "cal err g",
        "cal sd g",
        "mean err",
        "spread",
        "stated",
        "land"
    );
    for (c, law) in laws.iter().enumerate() {
        let mine: Vec<&Traced> = flights
            .iter()
            .enumerate()
            .filter(|(i, _)| i % 10 == c)
            .map(|(_, t)| t)
            .collect();
        let lands = mine.iter().filter(|t| t.land.is_some()).count();
        for (x, l) in law.iter().enumerate() {
            let lam_true = truth.ratio_for(l.m_ref) * l.m_ref;
            let cal = l.mass(abar[x], 0.0).expect("a mass");
            let errs: Vec<f64> = mine
                .iter()
                .filter_map(|t| {
                    let r = t.ratio.get(x).copied().flatten()?;
                    let m = l.mass(r.mean, r.var).ok()?;
                    Some((m.mass - k.mass, m.sd()))
                })
                .map(|(e, _)| e)
                .collect();
            let sds: Vec<f64> = mine
                .iter()
                .filter_map(|t| {
                    let r = t.ratio.get(x).copied().flatten()?;
                    Some(l.mass(r.mean, r.var).ok()?.sd())
                })
                .collect();
            let mean = errs.iter().sum::<f64>() / errs.len() as f64;
            let spread = (errs.iter().map(|e| (e - mean).powi(2)).sum::<f64>()
                / (errs.len() as f64 - 1.0))
                .sqrt();
            println!(
                "{:>3} {:>4} {:>+8.2} {:>7.2} {:>7.3} {:>7.3} {:>+9.1} {:>8.1} {:>+8.1} {:>8.1} {:>8.1} {:>5}",
                c,
                x,
                100.0 * (l.lambda_ref / lam_true).ln(),
                100.0 * l.cov[0][0].sqrt(),
                l.gamma,
                l.gamma_sd(),
                1000.0 * (cal.mass - k.mass),
                1000.0 * cal.sd(),
                1000.0 * mean,
                1000.0 * spread,
                1000.0 * sds.iter().sum::<f64>() / sds.len() as f64,
                if x == 0 {
                    lands.to_string()
                } else {
                    String::new()
                }
            );
        }
        let fused: Vec<(f64, f64)> = mine.iter().filter_map(|t| t.mass).collect();
        let mean = fused.iter().map(|m| m.0 - k.mass).sum::<f64>() / fused.len() as f64;
        let sd = fused.iter().map(|m| m.1).sum::<f64>() / fused.len() as f64;
        println!(
            "    fused: mean error {:+.1} g, mean stated sd {:.1} g (mean error / sd {:+.2})",
            1000.0 * mean,
            1000.0 * sd,
            mean / sd
        );
        for (i, t) in flights.iter().enumerate().filter(|(i, _)| i % 10 == c) {
            if let Some([at, m, sd]) = t.land {
                println!(
                    "    LAND NOW flight {i} (seed {}): at {at:.0} s, mass {:.1} g, sd {:.1} g, {:+.2} sd from the truth",
                    base + i as u64,
                    1000.0 * m,
                    1000.0 * sd,
                    (m - k.mass) / sd
                );
            }
        }
    }
    // calibration error spread over fresh calibrations
    let fresh: Vec<Vec<(f64, f64)>> = (0..args.calibrations)
        .into_par_iter()
        .map(|c| {
            k.calibrated_laws(cal_seed(1000 + c))
                .iter()
                .zip(&abar)
                .map(|(l, a)| {
                    let m = l.mass(*a, 0.0).expect("a mass");
                    (m.mass - k.mass, m.sd())
                })
                .collect()
        })
        .collect();
    let n = fresh.len() as f64;
    for x in 0..axes {
        let e: Vec<f64> = fresh.iter().map(|v| v[x].0).collect();
        let mean = e.iter().sum::<f64>() / n;
        let sd = (e.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let rms = (e.iter().map(|v| v * v).sum::<f64>() / n).sqrt();
        let stated = (fresh.iter().map(|v| v[x].1.powi(2)).sum::<f64>() / n).sqrt();
        println!(
            "axis {x}: calibration error over {n} calibrations: mean {:+.1} g, sd {:.1} g, RMS {:.1} g; stated sd (RMS) {:.1} g; RMS / stated {:.2}",
            1000.0 * mean,
            1000.0 * sd,
            1000.0 * rms,
            1000.0 * stated,
            rms / stated
        );
    }
    if axes == 2 {
        let e0: Vec<f64> = fresh.iter().map(|v| v[0].0).collect();
        let e1: Vec<f64> = fresh.iter().map(|v| v[1].0).collect();
        let m0 = e0.iter().sum::<f64>() / n;
        let m1 = e1.iter().sum::<f64>() / n;
        let cov: f64 = e0
            .iter()
            .zip(&e1)
            .map(|(a, b)| (a - m0) * (b - m1))
            .sum::<f64>();
        let v0: f64 = e0.iter().map(|a| (a - m0).powi(2)).sum::<f64>();
        let v1: f64 = e1.iter().map(|b| (b - m1).powi(2)).sum::<f64>();
        println!(
            "correlation of the two axes' calibration errors: {:.2}",
            cov / (v0 * v1).sqrt()
        );
    }
    // each calibration flight alone (its ratio and stated variance, as the
    // calibration takes them): spread against the stated sd, and the
    // correlation of the two masses' errors (each flight on its own
    // seed, as `Kind::calibrated_laws` flies them)
    let cfg = CalibrateConfig {
        drag_exponent: Some(truth.gamma),
        ..settings::calibrate(&settings::defaults(), None)
    };
    let masses: Vec<f64> = if k.mismatch {
        vec![0.455, 0.582]
    } else {
        vec![0.455]
    };
    let per_flight: Vec<Vec<Vec<(f64, f64)>>> = (0..args.calibrations)
        .into_par_iter()
        .map(|c| {
            masses
                .iter()
                .zip(0..)
                .map(|(m, mi)| {
                    let mut cap = Capture::new(*m);
                    let seed = cal_seed(1000 + c) + mi;
                    for s in simulate(&k.scenario(*m, 90.0, seed)).samples() {
                        cap.push(&s);
                    }
                    let r = cap.ratios("cal", &cfg).expect("a calibration flight");
                    from_ratios(vec![r], &cfg, 0)
                        .expect("a law")
                        .laws()
                        .iter()
                        .map(|l| ((l.lambda_ref / l.m_ref).ln(), l.cov[0][0].sqrt()))
                        .collect()
                })
                .collect()
        })
        .collect();
    for (mi, m) in masses.iter().enumerate() {
        for x in 0..axes {
            let v: Vec<(f64, f64)> = per_flight.iter().map(|f| f[mi][x]).collect();
            let mean = v.iter().map(|p| p.0).sum::<f64>() / n;
            let sd = (v.iter().map(|p| (p.0 - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
            let stated = (v.iter().map(|p| p.1 * p.1).sum::<f64>() / n).sqrt();
            println!(
                "calibration flight at {m} kg, axis {x}: ratio spread {:.2} %, stated {:.2} % (RMS), spread / stated {:.2}",
                100.0 * sd,
                100.0 * stated,
                sd / stated
            );
        }
    }
    if masses.len() == 2 {
        for x in 0..axes {
            let e0: Vec<f64> = per_flight.iter().map(|f| f[0][x].0).collect();
            let e1: Vec<f64> = per_flight.iter().map(|f| f[1][x].0).collect();
            let m0 = e0.iter().sum::<f64>() / n;
            let m1 = e1.iter().sum::<f64>() / n;
            let cov: f64 = e0.iter().zip(&e1).map(|(a, b)| (a - m0) * (b - m1)).sum();
            let v0: f64 = e0.iter().map(|a| (a - m0).powi(2)).sum();
            let v1: f64 = e1.iter().map(|b| (b - m1).powi(2)).sum();
            println!(
                "axis {x}: correlation of the two calibration flights' ratio errors (own seeds): {:.2}",
                cov / (v0 * v1).sqrt()
            );
        }
    }
}
