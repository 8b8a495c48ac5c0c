//! `cargo run --release --example thrust_null_rate -- [--hours H] [--seed S]`:
//! the thrust channel's null rate, changes decided per flight hour where
//! no mass changed, with a 95 % interval (exact Poisson), on
//!
//! - the sixteen real flights of `../shared/data/real-flight-logs/`
//!   (none changed its payload), whole and split in halves (each half a
//!   segment of its own: the halves' starts are mid-flight, where the
//!   channel has learned nothing yet);
//! - simulated unchanged flights (90 s, the paper's vehicle with the
//!   vertical channel): the exact model, `--mismatch`'s broken model
//!   (`Mismatch::test_vehicle()`), and the broken model with climbs and
//!   descents on 10-minute flights with the battery sagging.
//!
//! The tracker runs at the pipeline's share of the configured false-alarm
//! rate (`alerts.false_alarms_per_hour / 2`: the drag channel has the
//! other half). "changes" counts the change test on `y` (a payload or a
//! thrust loss to the decider), "motors" the imbalance test's decisions,
//! "track z" the relative mass track's blocks against the segment's start
//! in units of their stated sd (flat within it: an rms near 1), with the
//! time of the largest, and the level's slow part the tracker learned by
//! the flight's end (`src/estimate/thrust/drift.rs`).

#[path = "common/real_logs.rs"]
mod real_logs;
use massest::estimate::thrust::{ThrustConfig, ThrustTracker};
use massest::ingest::read_log;
use massest::sample::{FlightSample, Input};
use massest::settings;
use massest::sim::{Mismatch, Scenario, VerticalScenario, simulate};
use rayon::prelude::*;

/// Changes and flight time of some flights.
#[derive(Debug, Clone, Copy, Default)]
struct Count {
    flights: usize,
    hours: f64,
    changes: usize,
    motors: usize,
    /// Sum of squares, count and largest `|z|` of the track's blocks,
    /// `z = (m / m_ref - 1) / sd`: flat within the stated sd is rms 1.
    z2: f64,
    zn: usize,
    zmax: f64,
    /// Sensor time of the largest `|z|`, s.
    zmax_at: f64,
    /// The slow part learned at the flight's end: sd and walk per minute.
    slow_sd: f64,
    walk_min: f64,
}

impl Count {
    fn z_rms(&self) -> f64 {
        (self.z2 / self.zn.max(1) as f64).sqrt()
    }
}

impl std::ops::Add for Count {
    type Output = Count;
    fn add(self, o: Count) -> Count {
        Count {
            flights: self.flights + o.flights,
            hours: self.hours + o.hours,
            changes: self.changes + o.changes,
            motors: self.motors + o.motors,
            z2: self.z2 + o.z2,
            zn: self.zn + o.zn,
            zmax: self.zmax.max(o.zmax),
            zmax_at: if o.zmax > self.zmax {
                o.zmax_at
            } else {
                self.zmax_at
            },
            slow_sd: o.slow_sd,
            walk_min: o.walk_min,
        }
    }
}

fn config() -> ThrustConfig {
    ThrustConfig {
        false_alarms_per_hour: settings::defaults().alerts.false_alarms_per_hour / 2.0,
        ..ThrustConfig::default()
    }
}

/// The tracker on `samples`: one flight's count.
fn count(samples: impl Iterator<Item = FlightSample>) -> Count {
    let mut t = ThrustTracker::new(config()).expect("valid settings");
    let mut c = Count {
        flights: 1,
        ..Count::default()
    };
    let mut seconds = 0.0;
    for s in samples {
        seconds += s.period_s;
        if let Some(o) = t.push(&s) {
            c.changes += usize::from(o.change.is_some());
            c.motors += usize::from(o.imbalance_change);
            (c.slow_sd, c.walk_min) = (o.drift.slow_var.sqrt(), (60.0 * o.drift.walk).sqrt());
            if let Some(r) = o.relative_mass.filter(|r| r.var > 0.0) {
                let z = (r.mean - 1.0) / r.var.sqrt();
                c.z2 += z * z;
                c.zn += 1;
                if z.abs() > c.zmax {
                    (c.zmax, c.zmax_at) = (z.abs(), o.block.end_s);
                }
            }
        }
    }
    c.hours = seconds / 3600.0;
    c
}

/// P(X <= k) for X ~ Poisson(lambda).
fn poisson_cdf(k: usize, lambda: f64) -> f64 {
    let (mut term, mut sum) = ((-lambda).exp(), 0.0);
    for i in 0..=k {
        if i > 0 {
            term *= lambda / i as f64;
        }
        sum += term;
    }
    sum
}

/// The lambda at which `f(lambda)` (monotone) crosses `target`, by bisection.
fn solve(f: impl Fn(f64) -> f64, target: f64, increasing: bool) -> f64 {
    let (mut lo, mut hi) = (0.0, 1000.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if (f(mid) < target) == increasing {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The exact 95 % interval of a Poisson mean after `k` events.
fn interval(k: usize) -> (f64, f64) {
    let upper = solve(|l| poisson_cdf(k, l), 0.025, false);
    let lower = if k == 0 {
        0.0
    } else {
        solve(|l| 1.0 - poisson_cdf(k - 1, l), 0.025, true)
    };
    (lower, upper)
}

fn row(kind: &str, c: Count) {
    let (lo, hi) = interval(c.changes);
    let h = c.hours.max(1e-12);
    println!(
        "| {kind} | {} | {:.2} | {} | {:.1} ({:.1} to {:.1}) | {} | {:.2}, {:.1} | |",
        c.flights,
        c.hours,
        c.changes,
        c.changes as f64 / h,
        lo / h,
        hi / h,
        c.motors,
        c.z_rms(),
        c.zmax
    );
}

fn real_flights() -> anyhow::Result<Vec<(String, Vec<FlightSample>)>> {
    let files = real_logs::real_logs()?;
    let reader = settings::reader(&settings::defaults());
    let mut out = Vec::new();
    for path in files {
        let bytes = std::fs::read(&path)?;
        let mut samples = Vec::new();
        read_log(&bytes[..], &reader, |i| {
            if let Input::Sample(s) = i {
                samples.extend(s.with_fill());
            }
        })?;
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
        out.push((name.unwrap_or_default(), samples));
    }
    Ok(out)
}

/// The two halves of a flight by sensor time, the second a new segment.
fn halves(samples: &[FlightSample]) -> [Vec<FlightSample>; 2] {
    let (Some(a), Some(b)) = (samples.first(), samples.last()) else {
        return [Vec::new(), Vec::new()];
    };
    let mid = 0.5 * (a.sensor_s + b.sensor_s);
    let k = samples.partition_point(|s| s.sensor_s < mid);
    let mut second = samples[k..].to_vec();
    if let Some(s) = second.first_mut() {
        s.new_segment = true;
    }
    [samples[..k].to_vec(), second]
}

fn simulated(kind: &str, hours: f64, seed: u64) -> Count {
    let seconds = if kind == "climbs" { 600.0 } else { 90.0 };
    let n = (hours * 3600.0 / seconds).ceil() as u64;
    (0..n)
        .into_par_iter()
        .map(|i| {
            let mass = 0.455;
            let mut s = Scenario::paper(mass, seed + 1000 * i).with_duration(seconds);
            let mut v = VerticalScenario::quad(mass).with_battery_for(seconds);
            if kind != "exact" {
                s.mismatch = Mismatch::test_vehicle();
            }
            v.profile.climbs = kind == "climbs";
            s.vertical = Some(v);
            count(simulate(&s).samples().into_iter())
        })
        .reduce(Count::default, |a, b| a + b)
}

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let (mut hours, mut seed) = (2.0, 77_000u64);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--hours" => hours = args.next().and_then(|v| v.parse().ok()).unwrap_or(hours),
            "--seed" => seed = args.next().and_then(|v| v.parse().ok()).unwrap_or(seed),
            other => anyhow::bail!("unknown argument {other}"),
        }
    }
    let cfg = config();
    println!(
        "thrust channel null rate: {} false alarms per hour stated, min_change {}",
        cfg.false_alarms_per_hour, cfg.min_change
    );
    println!(
        "| data | flights | hours | changes | per hour (95 %) | motors' changes | track z rms, max | slow part at the end: sd, walk per minute |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let real = real_flights()?;
    let mut whole = Count::default();
    let mut half = Count::default();
    for (name, samples) in &real {
        let c = count(samples.iter().copied());
        let [a, b] = halves(samples);
        let h = count(a.into_iter()) + count(b.into_iter());
        println!(
            "| {name} | | {:.3} | {} (halves {}) | | {} | {:.2}, {:.1} at {:.1} s | {:.4}, {:.4} |",
            c.hours,
            c.changes,
            h.changes,
            c.motors,
            c.z_rms(),
            c.zmax,
            c.zmax_at,
            c.slow_sd,
            c.walk_min
        );
        whole = whole + c;
        half = half + Count { flights: 2, ..h };
    }
    row("16 real flights, whole", whole);
    row("16 real flights, halves", half);
    for kind in ["exact", "mismatch", "climbs"] {
        row(&format!("simulated, {kind}"), simulated(kind, hours, seed));
    }
    Ok(())
}
