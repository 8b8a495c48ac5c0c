//! `cargo run --release --example sd_check -- [--flights N]`: is the
//! segment estimator's stated sd honest? Many simulated flights (the paper
//! scenario on one and two axes, 55 s and 90 s; the mismatch vehicle)
//! through the full pipeline, and per kind of flight the statistics of the
//! final estimate against the simulator's truth:
//!
//! ```text
//! z = (estimate - truth) / stated sd
//! coverage = share of flights with |z| <= 1.96,   spread = sd(z)
//! ```
//!
//! An honest sd gives `sd(z)` near 1 (within `1 / sqrt(2 N)` sampling
//! error) and coverage near 95 %. The ratio `a` per axis is compared with
//! the true `lambda(m) / m`, so no calibration error enters; the mass with
//! the exact drag law (paper scenario: the same thing in grams) or, for
//! the mismatch vehicle, with a law fitted per flight on two fresh flights
//! at 0.455 and 0.582 kg (its truth is the mass, not a ratio the model
//! cannot represent). A test tool, not part of the shipped binary.
//!
//! `--after-change`: instead, paper-scenario flights (roll, 90 s) with
//! +127 g at 45 s, the segment tracker and the change decider driven as
//! the pipeline drives them, and after the split the ratio LAND NOW
//! decides on (the segment without its first block) at 9 to 20 blocks
//! against the true post-change ratio: the rms of `z` with the stated
//! variance, the model-based one and the white-noise one (whose mean
//! square is the noise scale that would be honest there). Flights whose
//! change is placed before the true time are left out (their segment
//! holds pre-change data).

// shared with null_rate, which reads the changes this one only counts
#[allow(dead_code)]
#[path = "common/flights.rs"]
mod flights;

use clap::Parser;
use flights::{FlightResult, Kind, fly};
use massest::decide::change_decider::ChangeDecider;
use massest::decide::mass_map::MassMap;
use massest::estimate::segments::SegmentTracker;
use massest::sample::{AxisSample, AxisSeries};
use massest::sim::{PayloadStep, simulate};
use rayon::prelude::*;

/// The sd check.
#[derive(Debug, Parser)]
struct Args {
    /// Flights per kind.
    #[arg(long, default_value_t = 200)]
    flights: u64,
    /// First seed.
    #[arg(long, default_value_t = 20_000)]
    seed: u64,
    /// Also the ratio's statistics with each of the segment estimator's
    /// variances alone (the segment tracker run as the pipeline runs it
    /// on an unchanged flight).
    #[arg(long)]
    components: bool,
    /// Only the components (no pipeline runs), and every flight's final
    /// ratio, truth and variances as CSV lines to this file.
    #[arg(long)]
    dump: Option<std::path::PathBuf>,
    /// Only the post-change check of the module docs, on this many flights.
    #[arg(long)]
    after_change: Option<u64>,
}

const KINDS: [Kind; 6] = [
    Kind::new("paper roll 55 s", 0.510, 55.0, false, false),
    Kind::new("paper roll 90 s", 0.455, 90.0, false, false),
    Kind::new("paper both 55 s", 0.510, 55.0, true, false),
    Kind::new("paper both 90 s", 0.455, 90.0, true, false),
    Kind::new("mismatch roll 90 s", 0.510, 90.0, false, true),
    Kind::new("mismatch both 90 s", 0.510, 90.0, true, true),
];

/// Errors and stated sds of one quantity over flights.
#[derive(Default)]
struct Stats {
    err: Vec<f64>,
    sd: Vec<f64>,
}

impl Stats {
    fn push(&mut self, err: f64, sd: f64) {
        self.err.push(err);
        self.sd.push(sd);
    }

    /// `mean error, RMSE, mean sd, sd(z), coverage, worst |z|` with errors
    /// and sds times `scale`.
    fn row(&self, scale: f64) -> String {
        let n = self.err.len() as f64;
        if n < 2.0 {
            return "no estimates".into();
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let z: Vec<f64> = self.err.iter().zip(&self.sd).map(|(e, s)| e / s).collect();
        let zm = mean(&z);
        let zsd = (z.iter().map(|v| (v - zm).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let rmse = (self.err.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
        let cover = z.iter().filter(|v| v.abs() <= 1.96).count() as f64 / n;
        let worst = z.iter().fold(0.0f64, |w, v| w.max(v.abs()));
        format!(
            "{:>8.2} {:>8.2} {:>8.2} {:>7.2} {:>6.1} % {:>6.2}",
            scale * mean(&self.err),
            scale * rmse,
            scale * mean(&self.sd),
            zsd,
            100.0 * cover,
            worst
        )
    }
}

fn one(k: &Kind, seed: u64) -> FlightResult {
    let laws = if k.mismatch {
        k.calibrated_laws(seed + 1_000_000)
    } else {
        k.exact_laws()
    };
    fly(&simulate(&k.scenario(k.mass, k.seconds, seed)), &laws)
}

/// The final ratio of each axis with its variances `[stated, sandwich,
/// empirical, model]`, from the segment tracker fed as the pipeline feeds
/// it on an unchanged flight (`learn` after every scan, clean below 3 sd).
fn components(k: &Kind, seed: u64) -> Vec<(f64, [f64; 6])> {
    let f = simulate(&k.scenario(k.mass, k.seconds, seed));
    let axes = if k.pitch { 2 } else { 1 };
    let mut t = SegmentTracker::new(flights::config().segments(f.ts), axes).expect("a tracker");
    let sample = |a: &AxisSeries, i: usize| AxisSample {
        gyro: a.gyro[i],
        accel: a.accel[i],
        reference: a.reference[i],
    };
    for i in 0..f.roll.len() {
        let mut s = vec![sample(&f.roll, i)];
        s.extend(f.pitch.as_ref().map(|p| sample(p, i)));
        if t.push(i as f64 * f.ts, &s) && t.publishable() {
            let r = t.ratios();
            let c = t.candidate(&r);
            t.learn_from_scan(&r, c.as_ref());
        }
    }
    t.ratios()
        .into_iter()
        .flatten()
        .map(|r| {
            let model = r.var_model.unwrap_or(f64::NAN);
            let blocks = r.influence.len() as f64;
            (
                r.a,
                [
                    r.var,
                    r.var_sandwich,
                    r.var_empirical,
                    model,
                    r.var_white,
                    blocks,
                ],
            )
        })
        .collect()
}

fn print_components(k: &Kind, args: &Args, dump: &mut Option<std::fs::File>) {
    let per: Vec<Vec<(f64, [f64; 6])>> = (0..args.flights)
        .into_par_iter()
        .map(|i| components(k, args.seed + i))
        .collect();
    let truth = k.true_ratio();
    if let Some(f) = dump {
        use std::io::Write;
        for (axis, (a, v)) in per.iter().flat_map(|p| p.iter().enumerate()) {
            let v: Vec<String> = v.iter().map(|x| format!("{x:e}")).collect();
            writeln!(f, "{},{axis},{a:e},{truth:e},{}", k.name, v.join(",")).expect("a dump");
        }
    }
    for (j, name) in ["stated", "sandwich", "empirical", "model"]
        .iter()
        .enumerate()
    {
        let mut st = Stats::default();
        for (a, v) in per.iter().flatten() {
            if v[j].is_finite() {
                st.push((a - truth) / truth, v[j].sqrt() / truth);
            }
        }
        println!("{:<20} {:<12} {}", "", format!("a: {name}"), st.row(100.0));
    }
}

/// Per block count 9 to 20 after a +127 g change: `(z stated, z model,
/// z white)` of the ratio LAND NOW decides on (module docs).
fn after_change(seed: u64) -> Vec<(usize, [f64; 3])> {
    let k = Kind::new("paper roll 90 s, +127 g", 0.455, 90.0, false, false);
    let mut sc = k.scenario(k.mass, k.seconds, seed);
    sc.payload = Some(PayloadStep {
        at_s: 45.0,
        kg: 0.127,
    });
    let truth = sc.ratio_for(k.mass + 0.127);
    let f = simulate(&sc);
    let cfg = flights::config();
    let mut t = SegmentTracker::new(cfg.segments(f.ts), 1).expect("a tracker");
    let mut decider = ChangeDecider::new(&cfg, 1);
    let masses = MassMap::new(Some(k.exact_laws()), 1).expect("a law");
    let mut out = Vec::new();
    for i in 0..f.roll.len() {
        let s = AxisSample {
            gyro: f.roll.gyro[i],
            accel: f.roll.accel[i],
            reference: f.roll.reference[i],
        };
        let now = i as f64 * f.ts;
        if !t.push(now, &[s]) || !t.publishable() {
            continue;
        }
        let r = t.ratios();
        decider.scan(&mut t, &r, &masses, now);
        let n = t.blocks();
        let late = t.block_start_s(0).is_some_and(|s| s >= 45.0 - 1e-6);
        if !(t.after_change() && late && (9..=20).contains(&n)) {
            continue;
        }
        if let Some(r) = t.ratio_between(0, 1, n) {
            let z = |var: f64| (r.a - truth) / var.sqrt();
            let model = r.var_model.unwrap_or(f64::NAN);
            out.push((n, [z(r.var), z(model), z(r.var_white)]));
        }
    }
    out
}

fn print_after_change(flights: u64, seed: u64) {
    let per: Vec<(usize, [f64; 3])> = (0..flights)
        .into_par_iter()
        .flat_map_iter(|i| after_change(seed + i))
        .collect();
    println!("blocks  decisions  rms z: stated  model  white");
    for n in 9..=20 {
        let z: Vec<&[f64; 3]> = per.iter().filter(|p| p.0 == n).map(|p| &p.1).collect();
        let rms = |j: usize| {
            let v: Vec<f64> = z.iter().map(|z| z[j]).filter(|x| x.is_finite()).collect();
            (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
        };
        println!(
            "{n:>6} {:>10} {:>14.2} {:>6.2} {:>6.2}",
            z.len(),
            rms(0),
            rms(1),
            rms(2)
        );
    }
}

fn main() {
    let args = Args::parse();
    let started = std::time::Instant::now();
    if let Some(n) = args.after_change {
        print_after_change(n, args.seed);
        println!("{:.1} s", started.elapsed().as_secs_f64());
        return;
    }
    let mut dump = args
        .dump
        .as_ref()
        .map(|p| std::fs::File::create(p).expect("a dump file"));
    println!(
        "sd_check: {} flights per kind, seeds from {}",
        args.flights, args.seed
    );
    println!(
        "{:<20} {:<12} {:>8} {:>8} {:>8} {:>7} {:>8} {:>6} {:>7} {:>8} {:>9}",
        "kind",
        "quantity",
        "mean err",
        "RMSE",
        "mean sd",
        "sd(z)",
        "cover",
        "worst",
        "alerts",
        "changes",
        "max stat"
    );
    for k in &KINDS {
        if dump.is_some() {
            println!("{}", k.name);
            print_components(k, &args, &mut dump);
            continue;
        }
        let results: Vec<FlightResult> = (0..args.flights)
            .into_par_iter()
            .map(|i| one(k, args.seed + i))
            .collect();
        let truth = k.true_ratio();
        let (mut ratio, mut mass) = (Stats::default(), Stats::default());
        for r in &results {
            for g in r.ratio.iter().flatten() {
                ratio.push((g.mean - truth) / truth, g.sd() / truth);
            }
            if let Some(m) = r.mass {
                mass.push(m.mass - k.mass, m.sd());
            }
        }
        let alerts: usize = results.iter().map(|r| r.warnings + r.land).sum();
        let changes: usize = results.iter().map(|r| r.changes).sum();
        let stat = results.iter().map(|r| r.worst_stat).fold(0.0, f64::max);
        println!(
            "{:<20} {:<12} {} {:>7} {:>8} {:>9.1}",
            k.name,
            "ratio, %",
            ratio.row(100.0),
            alerts,
            changes,
            stat
        );
        println!("{:<20} {:<12} {}", "", "mass, g", mass.row(1000.0));
        if args.components {
            print_components(k, &args, &mut dump);
        }
    }
    println!("{:.1} s", started.elapsed().as_secs_f64());
}
