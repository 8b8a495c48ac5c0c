//! `cargo run --release --example null_rate -- [--hours H]`: the
//! estimator's false-alarm rate, measured. Unchanged simulated flights
//! (the paper scenario at 0.455 kg and the mismatch vehicle at 0.510 kg;
//! roll only and both axes; 90 s and 10-minute flights, an equal share of
//! the hours each) through the full pipeline with a calibration made as a
//! pilot would (docs/segments.sh's), counting payload warnings and LAND
//! NOW (the limit, 0.55 kg, is above every true mass here). The rate per
//! flight hour with its exact Poisson (Garwood) 95 % interval:
//!
//! ```text
//! [L, U] with P(X >= k | L T) = 0.025 and P(X <= k | U T) = 0.025
//! ```
//!
//! (`k` alarms in `T` hours; 0 alarms in 200 h give [0, 0.018]), against
//! the configured `alerts.false_alarms_per_hour`. A test tool, not part of
//! the shipped binary.

// shared with sd_check, which reads the final estimates this one does not
#[allow(dead_code)]
#[path = "common/flights.rs"]
mod flights;

use clap::Parser;
use flights::{FlightResult, NULL_KINDS, fly};
use massest::drag_law::DragLaw;
use massest::settings;
use massest::sim::simulate;
use rayon::prelude::*;

/// The null-rate benchmark.
#[derive(Debug, Parser)]
struct Args {
    /// Flight hours in all (shared equally by the eight kinds).
    #[arg(long, default_value_t = 200.0)]
    hours: f64,
    /// First seed.
    #[arg(long, default_value_t = 300_000)]
    seed: u64,
    /// Only the kinds whose name contains this.
    #[arg(long)]
    only: Option<String>,
    /// Only these flights of each kind (their index from the first seed of
    /// the kind), to rerun the alarming ones.
    #[arg(long, value_delimiter = ',')]
    flights: Vec<u64>,
}

/// `P(X <= k)` for `X ~ Poisson(mu)`.
fn poisson_cdf(k: usize, mu: f64) -> f64 {
    let mut term = (-mu).exp();
    let mut sum = term;
    for i in 1..=k {
        term *= mu / i as f64;
        sum += term;
    }
    sum
}

/// The `mu` in `[0, hi]` where the decreasing `f(mu)` crosses `target`.
fn solve_decreasing(f: impl Fn(f64) -> f64, target: f64, hi: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, hi);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Garwood's exact 95 % interval for the mean of a Poisson count `k`.
fn garwood(k: usize) -> (f64, f64) {
    let hi = 10.0 * (k as f64 + 10.0);
    let upper = solve_decreasing(|mu| poisson_cdf(k, mu), 0.025, hi);
    let lower = if k == 0 {
        0.0
    } else {
        // P(X >= k) = 1 - P(X <= k - 1) increases with mu
        solve_decreasing(|mu| poisson_cdf(k - 1, mu), 0.975, hi)
    };
    (lower, upper)
}

/// Calibrations per kind: flights are spread over this many, so that one
/// unlucky calibration does not stand for all of them.
const CALIBRATIONS: u64 = 10;

fn main() {
    let args = Args::parse();
    let started = std::time::Instant::now();
    let rate = settings::defaults().alerts.false_alarms_per_hour;
    println!(
        "null_rate: {} flight hours, seeds from {}, configured rate {rate} per hour",
        args.hours, args.seed
    );
    println!(
        "{:<20} {:>7} {:>7} {:>8} {:>5} {:>8} {:>8} {:>9}",
        "kind", "flights", "hours", "warnings", "land", "changes", "max stat", "threshold"
    );
    let threshold = massest::pipeline::Pipeline::new(flights::config(), 0.005, 1, None)
        .expect("a pipeline")
        .threshold();
    let (mut total_h, mut total_warn, mut total_land) = (0.0, 0usize, 0usize);
    for (ki, k) in NULL_KINDS.iter().enumerate() {
        if args
            .only
            .as_ref()
            .is_some_and(|o| !k.name.contains(o.as_str()))
        {
            continue;
        }
        let n = (args.hours / NULL_KINDS.len() as f64 * 3600.0 / k.seconds).ceil() as u64;
        let base = args.seed + 1_000_000 * ki as u64;
        let laws: Vec<Vec<DragLaw>> = (0..CALIBRATIONS)
            .into_par_iter()
            .map(|c| k.calibrated_laws(base + 900_000 + 10 * c))
            .collect();
        let idx: Vec<u64> = if args.flights.is_empty() {
            (0..n).collect()
        } else {
            args.flights.clone()
        };
        let n = idx.len() as u64;
        let results: Vec<FlightResult> = idx
            .par_iter()
            .map(|&i| {
                let f = simulate(&k.scenario(k.mass, k.seconds, base + i));
                fly(&f, &laws[(i % CALIBRATIONS) as usize])
            })
            .collect();
        let hours = n as f64 * k.seconds / 3600.0;
        let warn: usize = results.iter().map(|r| r.warnings).sum();
        let land = results.iter().filter(|r| r.land > 0).count();
        let changes: usize = results.iter().map(|r| r.changes).sum();
        let stat = results.iter().map(|r| r.worst_stat).fold(0.0, f64::max);
        println!(
            "{:<20} {:>7} {:>7.1} {:>8} {:>5} {:>8} {:>8.1} {:>9.2}",
            k.name, n, hours, warn, land, changes, stat, threshold
        );
        for (&i, r) in idx.iter().zip(&results) {
            for [at, t, stat] in &r.decided {
                println!(
                    "  change in flight {i} (seed {}): decided at {at:.0} s, placed at {t:.0} s, statistic {stat:.1}",
                    base + i
                );
            }
            if r.land > 0 {
                println!(
                    "  LAND NOW in flight {i} (seed {}, calibration {})",
                    base + i,
                    i % CALIBRATIONS
                );
            }
        }
        total_h += hours;
        total_warn += warn;
        total_land += land;
    }
    let per_hour = |k: usize| {
        let (lo, hi) = garwood(k);
        format!(
            "{k} in {total_h:.1} h: {:.4} per hour, 95 % interval [{:.4}, {:.4}]",
            k as f64 / total_h,
            lo / total_h,
            hi / total_h
        )
    };
    println!("payload warnings: {}", per_hour(total_warn));
    println!("flights with LAND NOW: {}", per_hour(total_land));
    println!(
        "configured {rate} per hour; {:.0} s",
        started.elapsed().as_secs_f64()
    );
}
