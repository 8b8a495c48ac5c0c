//! `cargo run --release --example change_trace -- --kind K --flight I`:
//! where a payload warning on an unchanged vehicle comes from. Flies one
//! `null_rate` flight (same seed, same calibration) through the segment
//! tracker and the change decider as the pipeline does, and prints every
//! scan whose best split reaches half the threshold: its time, split,
//! statistic, and per axis the two parts, that axis's own statistic
//! `r_i^2 / v_i`, and the correlation of the two axes' block influences
//! (`h_b / sqrt(i_b)`, the per-block ratio offsets scaled to equal
//! variance), which the pooled statistic takes as zero. A test tool, not
//! part of the shipped binary.

#[allow(dead_code)]
#[path = "common/flights.rs"]
mod flights;

use clap::Parser;
use flights::{Kind, NULL_KINDS, config};
use massest::decide::change_decider::ChangeDecider;
use massest::decide::mass_map::MassMap;
use massest::estimate::segment_solve::RunRatio;
use massest::estimate::segments::SegmentTracker;
use massest::sample::{AxisSample, AxisSeries};
use massest::sim::simulate;
use rayon::prelude::*;

#[derive(Debug, Parser)]
struct Args {
    /// Index of the kind in null_rate's table (6: mismatch, both, 90 s).
    #[arg(long, default_value_t = 6)]
    kind: u64,
    /// The flight's index within its kind (null_rate's "flight I").
    #[arg(long, default_value_t = 0)]
    flight: u64,
    /// First seed, as null_rate's.
    #[arg(long, default_value_t = 300_000)]
    seed: u64,
    /// Instead of a trace: over this many flights of the kind, the two
    /// axes' relative changes at fixed splits of the whole flight (a third,
    /// half, two thirds), their spread in sd and their correlation.
    #[arg(long)]
    study: Option<u64>,
    /// With `--study`: end each flight after this many seconds.
    #[arg(long)]
    until_s: Option<f64>,
    /// Instead of a trace: over this many flights of the kind, the noise
    /// scale a tracker measures (the larger of the block sandwich and the
    /// empirical variance over the white-noise one) at 20, 40 and 80
    /// blocks: its quantiles.
    #[arg(long)]
    kappas: Option<u64>,
}

/// The noise scales of `--kappas` (see [`Args::kappas`]).
fn kappas(k: Kind, base: u64, n: u64) {
    let at = [20usize, 40, 80];
    let rows: Vec<Vec<f64>> = (0..n)
        .into_par_iter()
        .filter_map(|i| {
            let f = simulate(&k.scenario(k.mass, k.seconds, base + i));
            let mut tracker = SegmentTracker::new(config().segments(f.ts), 1).ok()?;
            let mut out = Vec::new();
            for t in 0..f.roll.len() {
                if tracker.push(t as f64 * f.ts, &[sample(&f.roll, t)]) && tracker.publishable() {
                    let r = tracker.ratios();
                    tracker.learn(&r, true);
                    if at.contains(&tracker.blocks())
                        && let Some(r) = r[0].as_ref()
                    {
                        out.push(r.var_sandwich.max(r.var_empirical) / r.var_white);
                    }
                }
            }
            (out.len() == at.len()).then_some(out)
        })
        .collect();
    for (c, b) in at.iter().enumerate() {
        let mut v: Vec<f64> = rows.iter().map(|r| r[c]).collect();
        v.sort_by(f64::total_cmp);
        let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
        println!(
            "{b} blocks: kappa quantiles 1 % {:.2}, 5 % {:.2}, 25 % {:.2}, median {:.2}, 75 % {:.2}, 95 % {:.2} ({} flights)",
            q(0.01),
            q(0.05),
            q(0.25),
            q(0.5),
            q(0.75),
            q(0.95),
            v.len()
        );
    }
}

/// Null_rate's calibrations per kind (flight `i` uses calibration `i % 10`).
const CALIBRATIONS: u64 = 10;

/// Correlation of `x` and `y` about zero (both are offsets from a fit).
fn correlation(x: &[f64], y: &[f64]) -> f64 {
    let xy: f64 = x.iter().zip(y).map(|(a, b)| a * b).sum();
    let xx: f64 = x.iter().map(|a| a * a).sum();
    let yy: f64 = y.iter().map(|b| b * b).sum();
    xy / (xx * yy).sqrt()
}

/// One axis's relative change at a split before block `j` of the whole
/// segment, in its sd (first-order parts at the stated variance).
fn z_at(r: &RunRatio, j: usize) -> f64 {
    let (hb, ib): (f64, f64) = (
        r.influence[..j].iter().sum(),
        r.information[..j].iter().sum(),
    );
    let (ha, ia): (f64, f64) = (
        r.influence[j..].iter().sum(),
        r.information[j..].iter().sum(),
    );
    (ha / ia - hb / ib) / (r.var * (1.0 / ia + 1.0 / ib)).sqrt()
}

/// The fixed-split study of `--study` (see [`Args::study`]).
fn study(k: Kind, base: u64, n: u64, until_s: Option<f64>) {
    let rows: Vec<(Vec<[f64; 2]>, f64, f64)> = (0..n)
        .into_par_iter()
        .filter_map(|i| {
            let f = simulate(&k.scenario(k.mass, k.seconds, base + i));
            let cfg = config();
            let mut tracker = SegmentTracker::new(cfg.segments(f.ts), 2).ok()?;
            let pitch = f.pitch.as_ref()?;
            let end = until_s.map_or(f.roll.len(), |u| ((u / f.ts) as usize).min(f.roll.len()));
            for t in 0..end {
                let s = [sample(&f.roll, t), sample(pitch, t)];
                if tracker.push(t as f64 * f.ts, &s) && tracker.publishable() {
                    let r = tracker.ratios();
                    tracker.learn(&r, true);
                }
            }
            let r = tracker.ratios();
            let (a, b) = (r[0].as_ref()?, r[1].as_ref()?);
            let nb = a.influence.len();
            let z = [nb / 3, nb / 2, 2 * nb / 3]
                .iter()
                .map(|j| [z_at(a, *j), z_at(b, *j)])
                .collect();
            let (x, y) = (scaled(a), scaled(b));
            Some((z, correlation(&x, &y), hac_correlation(&x, &y, 10)))
        })
        .collect();
    let m = rows.len() as f64;
    for (s, name) in ["a third", "half", "two thirds"].iter().enumerate() {
        let z0: Vec<f64> = rows.iter().map(|r| r.0[s][0]).collect();
        let z1: Vec<f64> = rows.iter().map(|r| r.0[s][1]).collect();
        let sd = |z: &[f64]| (z.iter().map(|v| v * v).sum::<f64>() / m).sqrt();
        let mean = |z: &[f64]| z.iter().sum::<f64>() / m;
        println!(
            "split at {name}: sd(z) roll {:.2}, pitch {:.2}; mean(z) {:+.2}, {:+.2}; correlation {:+.2} ({m} flights)",
            sd(&z0),
            sd(&z1),
            mean(&z0),
            mean(&z1),
            correlation(&z0, &z1)
        );
    }
    println!(
        "mean correlation of the axes' block influences: {:+.2}",
        rows.iter().map(|r| r.1).sum::<f64>() / m
    );
    let h: Vec<f64> = rows.iter().map(|r| r.2).collect();
    let hm = h.iter().sum::<f64>() / m;
    println!(
        "their correlation with 10 lags (Bartlett): mean {hm:+.2}, sd {:.2}",
        (h.iter().map(|v| (v - hm).powi(2)).sum::<f64>() / (m - 1.0)).sqrt()
    );
}

/// Bartlett-weighted cross-covariance of `x` and `y` over `lags` lags.
fn bartlett_cross(x: &[f64], y: &[f64], lags: usize) -> f64 {
    let mut v: f64 = x.iter().zip(y).map(|(a, b)| a * b).sum();
    for l in 1..=lags.min(x.len().saturating_sub(1)) {
        let w = 1.0 - l as f64 / (lags as f64 + 1.0);
        let c: f64 = x.iter().zip(&y[l..]).map(|(a, b)| a * b).sum::<f64>()
            + y.iter().zip(&x[l..]).map(|(a, b)| a * b).sum::<f64>();
        v += w * c;
    }
    v
}

/// The long-run correlation of `x` and `y` (Bartlett weights).
fn hac_correlation(x: &[f64], y: &[f64], lags: usize) -> f64 {
    bartlett_cross(x, y, lags) / (bartlett_cross(x, x, lags) * bartlett_cross(y, y, lags)).sqrt()
}

/// The residuals `e_b / sqrt(i_b)` about the two parts' ratios at a split
/// before `j` (the change scan's robust scale), and the scales over
/// white they give: the scan's, the per-block median's, medians of
/// groups of 3 and 5 blocks, and the lag-1..3 autocorrelations.
fn scales(r: &RunRatio, j: usize, p: &massest::estimate::change::Parts) -> String {
    let ib: f64 = r.information[..j].iter().sum();
    let v = p.before.var * ib;
    let e: Vec<(f64, f64)> = r
        .influence
        .iter()
        .zip(&r.information)
        .enumerate()
        .map(|(b, (h, i))| {
            let d = if b < j { p.before.mean } else { p.after.mean };
            (h - i * d, *i)
        })
        .collect();
    let grouped = |g: usize| {
        let mut m: Vec<f64> = e
            .chunks(g)
            .filter(|c| c.len() == g)
            .map(|c| {
                let (s, i) = c.iter().fold((0.0, 0.0), |a, x| (a.0 + x.0, a.1 + x.1));
                s * s / i
            })
            .collect();
        if m.is_empty() {
            return f64::NAN;
        }
        m.sort_by(f64::total_cmp);
        m[m.len() / 2] / 0.4549 / r.var_white
    };
    let z: Vec<f64> = e.iter().map(|(x, i)| x / i.sqrt()).collect();
    let ac = |l: usize| {
        let c: f64 = z.iter().zip(&z[l..]).map(|(a, b)| a * b).sum();
        c / z.iter().map(|a| a * a).sum::<f64>()
    };
    let itot: f64 = e.iter().map(|x| x.1).sum();
    let mean1 = e.iter().map(|x| x.0 * x.0).sum::<f64>() / itot;
    let sd1 = (e
        .iter()
        .map(|x| (x.0 * x.0 - mean1 * x.1).powi(2))
        .sum::<f64>())
    .sqrt()
        / itot;
    let ex: Vec<f64> = e.iter().map(|x| x.0).collect();
    let hac = bartlett_cross(&ex, &ex, 10) / itot;
    format!(
        "scan {:.2} mean1 {:.2} (sd {:.2}) hac10 {:.2} med1 {:.2} med3 {:.2} med5 {:.2} ac {:+.2} {:+.2} {:+.2}",
        v / r.var_white,
        mean1 / r.var_white,
        sd1 / r.var_white,
        hac / r.var_white,
        grouped(1),
        grouped(3),
        grouped(5),
        ac(1),
        ac(2),
        ac(3)
    )
}

/// Sample `i` of one axis.
fn sample(a: &AxisSeries, i: usize) -> AxisSample {
    AxisSample {
        gyro: a.gyro[i],
        accel: a.accel[i],
        reference: a.reference[i],
    }
}

/// Each block's influence over the root of its information share.
fn scaled(r: &RunRatio) -> Vec<f64> {
    r.influence
        .iter()
        .zip(&r.information)
        .map(|(h, w)| if *w > 0.0 { h / w.sqrt() } else { 0.0 })
        .collect()
}

fn main() {
    let args = Args::parse();
    let k = NULL_KINDS[args.kind as usize];
    let base = args.seed + 1_000_000 * args.kind;
    if let Some(n) = args.study {
        study(k, base, n, args.until_s);
        return;
    }
    if let Some(n) = args.kappas {
        kappas(k, base, n);
        return;
    }
    let seed = base + args.flight;
    let laws = k.calibrated_laws(base + 900_000 + 10 * (args.flight % CALIBRATIONS));
    let f = simulate(&k.scenario(k.mass, k.seconds, seed));
    let axes = if f.pitch.is_some() { 2 } else { 1 };
    let cfg = config();
    let mut tracker = SegmentTracker::new(cfg.segments(f.ts), axes).expect("a tracker");
    let masses = MassMap::new(Some(laws), axes).expect("a mass map");
    let mut decider = ChangeDecider::new(&cfg, axes);
    let thr = tracker.threshold();
    println!(
        "{} flight {} (seed {seed}), threshold {thr:.2}",
        k.name, args.flight
    );
    for i in 0..f.roll.len() {
        let mut s = vec![sample(&f.roll, i)];
        s.extend(f.pitch.as_ref().map(|p| sample(p, i)));
        let t = i as f64 * f.ts;
        if !tracker.push(t, &s) || !tracker.publishable() {
            continue;
        }
        let ratios = tracker.ratios();
        if let Some(c) = tracker.candidate(&ratios)
            && c.stat > 0.5 * thr
        {
            print!(
                "t {t:5.0} s, blocks {:3}, split {:3}, T {:6.1}{}, r {:+.4} (sd {:.4});",
                tracker.blocks(),
                c.block,
                c.stat,
                if c.settled { "" } else { " (unsettled)" },
                c.rel_change.mean,
                c.rel_change.sd()
            );
            for (x, p) in c.parts.iter().enumerate() {
                let (Some(p), Some(r)) = (p, ratios[x].as_ref()) else {
                    continue;
                };
                let ri = (p.after.mean - p.before.mean) / r.a;
                let vi = (p.after.var + p.before.var) / (r.a * r.a);
                print!(
                    " axis {x}: r {ri:+.4} sd {:.4} T {:.1} (at the stated variance {:.1}, var/white {:.2});",
                    vi.sqrt(),
                    ri * ri / vi,
                    z_at(r, c.block).powi(2),
                    r.var / r.var_white
                );
                print!(" {};", scales(r, c.block, p));
            }
            if let (Some(a), Some(b)) = (ratios[0].as_ref(), ratios.get(1).and_then(|r| r.as_ref()))
            {
                print!(
                    " axes' correlation {:+.2}",
                    correlation(&scaled(a), &scaled(b))
                );
            }
            println!();
        }
        if let Some(s) = decider.scan(&mut tracker, &ratios, &masses, t) {
            let c = s.change;
            println!(
                "  DECIDED at {t:.0} s: placed at {:.0} s, T {:.1}, dm {:?}",
                c.t_s,
                c.stat,
                c.delta.map(|d| (d.mass, d.sd()))
            );
        }
    }
}
