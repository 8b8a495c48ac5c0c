//! `cargo run --release --example thrust_bench -- [--flights N] [--case NAME]`:
//! issue 18's targets for the thrust channel, measured through the
//! estimator driver (the path replay and the daemon take) on simulated
//! flights with the model broken (`Mismatch::test_vehicle()`: the lateral
//! drag's and the vertical channel's), one axis of drag excitation, the
//! limit 0.55 kg, the smallest payload step 0.04 kg, a drag calibration
//! on three unchanged 0.455 kg flights.
//!
//! Cases: `land127` (+127 g at mid-flight: LAND NOW after the pick-up),
//! `warn55` (+55 g: payload warning, its size against the truth),
//! `warn45` (+45 g, +9.9 %: just above `min_change`),
//! `near80` (+80 g, 0.535 kg: under the limit, so LAND NOW is false),
//! `quiet90` (50 unchanged 90 s flights: any alert), `quiet600` (5
//! unchanged 10-minute flights with climbs and descents, the battery
//! sagging: any alert), `loss` (a motor losing 40 % of its thrust at
//! mid-flight: "Thrust loss" within 5 s, never a payload or LAND NOW),
//! `drag127` (the +127 g flights without the thrust channel: the drag
//! channel alone, as before), `calsd` (the thrust calibration's absolute
//! mass on unchanged flights against its stated sd: its coverage, and the
//! scatter between single-flight calibrations that measures the
//! between-flight prior). A test tool, not part of the shipped binary.

use clap::Parser;
use massest::calibrate::{Capture, from_ratios};
use massest::calibration::Calibration;
use massest::detect::{Alert, Severity};
use massest::driver::{Driver, Event};
use massest::estimate::thrust::{ThrustCalibration, ThrustConfig, ThrustTracker};
use massest::pipeline::{Change, Channel};
use massest::sample::Input;
use massest::settings;
use massest::sim::{Mismatch, PayloadStep, Scenario, ThrustLoss, VerticalScenario, simulate};
use rayon::prelude::*;

/// The benchmark's flags.
#[derive(Debug, Parser)]
struct Args {
    /// Flights per detection case.
    #[arg(long, default_value_t = 20)]
    flights: u64,
    /// Only this case.
    #[arg(long)]
    case: Option<String>,
    /// First seed.
    #[arg(long, default_value_t = 18_000)]
    seed: u64,
}

const MASS: f64 = 0.455;
const LIMIT: f64 = 0.55;

/// A flight of the mismatch vehicle, with or without the thrust channel.
fn scenario(seed: u64, seconds: f64, thrust: bool) -> Scenario {
    let mut s = Scenario::paper(MASS, seed).with_duration(seconds);
    s.mismatch = Mismatch::test_vehicle();
    s.gamma = 0.5;
    if thrust {
        s.vertical = Some(VerticalScenario::quad(MASS).with_battery_for(seconds));
    }
    s
}

/// The drag calibration on three unchanged flights at the known mass.
fn calibration(seed: u64, thrust: bool) -> Calibration {
    let cfg = settings::calibrate(&settings::defaults(), None);
    let flights = (0..3)
        .map(|k| {
            let mut c = Capture::new(MASS).with_thrust(ThrustConfig::default());
            for s in simulate(&scenario(seed + k, 90.0, thrust)).samples() {
                c.push(&s);
            }
            c.ratios(&format!("cal{k}"), &cfg)
                .expect("a calibration flight")
        })
        .collect();
    from_ratios(flights, &cfg, 0).expect("a calibration")
}

/// What one flight raised.
struct Flown {
    alerts: Vec<Alert>,
    changes: Vec<Change>,
    /// The published mass and its sd through the flight, `(t, kg, sd)`.
    masses: Vec<(f64, f64, f64)>,
}

fn fly(s: &Scenario, cal: &Calibration) -> Flown {
    let mut cfg = settings::defaults();
    cfg.alerts.max_mass_kg = LIMIT;
    cfg.alerts.payload_step_kg = 0.04;
    cfg.estimator.thrust_channel = true;
    let mut d = Driver::new(settings::driver(&cfg), Some(cal));
    let (mut alerts, mut masses) = (Vec::new(), Vec::new());
    for x in simulate(s).samples() {
        for e in d.feed(Input::Sample(x)) {
            if let Event::Output(o) = e {
                alerts.extend(o.alerts.iter().cloned());
                masses.extend(o.mass.map(|m| (o.t_s, m.mass, m.sd())));
            }
        }
    }
    let changes = d.pipeline().map_or_else(Vec::new, |p| p.changes().to_vec());
    Flown {
        alerts,
        changes,
        masses,
    }
}

fn first(f: &Flown, pick: impl Fn(&Alert) -> bool) -> Option<f64> {
    f.alerts.iter().find(|a| pick(a)).map(|a| a.t_s)
}

fn is_land(a: &Alert) -> bool {
    a.severity == Severity::Critical
}

fn is_payload(a: &Alert) -> bool {
    a.severity == Severity::Warning && a.text.starts_with("Payload")
}

fn is_loss(a: &Alert) -> bool {
    a.text.starts_with("Thrust loss")
}

/// `n/N, median, worst` of delays.
fn delays(v: &[Option<f64>]) -> String {
    let mut d: Vec<f64> = v.iter().flatten().copied().collect();
    d.sort_by(f64::total_cmp);
    if d.is_empty() {
        return format!("0/{}", v.len());
    }
    format!(
        "{}/{}, median {:.1} s, worst {:.1} s",
        d.len(),
        v.len(),
        d[d.len() / 2],
        d[d.len() - 1]
    )
}

fn detection(args: &Args, name: &str, kg: f64, thrust: bool) {
    let at = 45.0;
    let runs: Vec<(Flown, u64)> = (0..args.flights)
        .into_par_iter()
        .map(|i| {
            let seed = args.seed + 1000 * i;
            let cal = calibration(seed + 100, thrust);
            let mut s = scenario(seed, 90.0, thrust);
            s.payload = Some(PayloadStep { at_s: at, kg });
            (fly(&s, &cal), seed)
        })
        .collect();
    let after = |f: &Flown, pick: fn(&Alert) -> bool| first(f, pick).map(|t| t - at);
    let warn: Vec<_> = runs.iter().map(|(f, _)| after(f, is_payload)).collect();
    let land: Vec<_> = runs.iter().map(|(f, _)| after(f, is_land)).collect();
    let early: usize = runs
        .iter()
        .map(|(f, _)| f.alerts.iter().filter(|a| a.t_s < at).count())
        .sum();
    let size: Vec<f64> = runs
        .iter()
        .filter_map(|(f, _)| f.changes.first()?.delta.map(|d| (d.mass - kg) / MASS))
        .collect();
    let worst_size = size.iter().fold(0.0f64, |w, e| w.max(e.abs()));
    let channels: Vec<Channel> = runs
        .iter()
        .filter_map(|(f, _)| f.changes.first().map(|c| c.channel))
        .collect();
    println!(
        "{name} (+{:.0} g at {at} s, {} flights):",
        kg * 1000.0,
        runs.len()
    );
    println!("  payload warning: {}", delays(&warn));
    println!("  LAND NOW:        {}", delays(&land));
    println!("  alerts before the pick-up: {early}");
    for ((f, seed), l) in runs.iter().zip(&land) {
        if l.is_none() && kg + MASS > LIMIT {
            let m = f.masses.iter().find(|m| m.0 >= at + 2.0);
            let c = f.changes.first().map(|c| (c.t_s, c.delta, c.mass_after_kg));
            println!("  seed {seed}: no LAND NOW; 2 s after: {m:?}; change {c:?}");
        }
    }
    println!(
        "  size error / mass: worst {:.1} % over {} changes; channels {:?}",
        100.0 * worst_size,
        size.len(),
        channels
    );
    for after in [2.0, 10.0] {
        let z: Vec<(f64, f64)> = runs
            .iter()
            .filter_map(|(f, _)| f.masses.iter().find(|m| m.0 >= at + after))
            .map(|&(_, m, sd)| ((m - MASS - kg) / (MASS + kg), sd / (MASS + kg)))
            .collect();
        println!("  mass {after:.0} s after the pick-up: {}", coverage(&z));
    }
}

fn quiet(args: &Args, name: &str, flights: u64, seconds: f64) {
    let runs: Vec<(Flown, u64)> = (0..flights)
        .into_par_iter()
        .map(|i| {
            let seed = args.seed + 500_000 + 1000 * i;
            let cal = calibration(seed + 100, true);
            let mut s = scenario(seed, seconds, true);
            if let Some(v) = s.vertical.as_mut() {
                v.profile.climbs = seconds > 300.0;
            }
            (fly(&s, &cal), seed)
        })
        .collect();
    let alerts: usize = runs.iter().map(|(f, _)| f.alerts.len()).sum();
    println!("{name} ({flights} unchanged {seconds:.0} s flights): alerts of any kind {alerts}");
    for (f, seed) in &runs {
        for a in &f.alerts {
            println!("  seed {seed}: {:.1} s {:?} {}", a.t_s, a.severity, a.text);
        }
    }
}

fn loss(args: &Args) {
    let at = 45.0;
    let runs: Vec<(Flown, u64)> = (0..args.flights)
        .into_par_iter()
        .map(|i| {
            let seed = args.seed + 900_000 + 1000 * i;
            let cal = calibration(seed + 100, true);
            let mut s = scenario(seed, 90.0, true);
            if let Some(v) = s.vertical.as_mut() {
                v.thrust_loss = Some(ThrustLoss {
                    at_s: at,
                    motor: (i % 4) as usize,
                    fraction: 0.4,
                });
            }
            (fly(&s, &cal), seed)
        })
        .collect();
    let said: Vec<_> = runs
        .iter()
        .map(|(f, _)| first(f, is_loss).map(|t| t - at))
        .collect();
    let wrong: usize = runs
        .iter()
        .map(|(f, _)| {
            f.alerts
                .iter()
                .filter(|a| is_payload(a) || is_land(a))
                .count()
        })
        .sum();
    println!("loss (one motor -40 % at {at} s, {} flights):", runs.len());
    println!("  thrust loss said: {}", delays(&said));
    println!("  payload warnings or LAND NOW: {wrong}");
}

/// The absolute mass of an unchanged flight of `seed` by the calibration
/// `cal`: at the last block before `at_s` and at the end, as
/// `ln(m / truth)` and its sd.
fn absolute(seed: u64, cal: ThrustCalibration, at_s: f64) -> Option<[(f64, f64); 2]> {
    let mut t = ThrustTracker::with_calibration(ThrustConfig::default(), cal).ok()?;
    let (mut mid, mut end) = (None, None);
    for x in simulate(&scenario(seed, 90.0, true)).samples() {
        if let Some(o) = t.push(&x)
            && let Some(m) = o.absolute_mass
        {
            let g = ((m.mass / MASS).ln(), m.sd() / m.mass);
            if o.block.end_s < at_s {
                mid = Some(g);
            }
            end = Some(g);
        }
    }
    Some([mid?, end?])
}

/// `rms z, share of |z| < 1.645` and the errors' rms of `(error, sd)` pairs.
fn coverage(v: &[(f64, f64)]) -> String {
    let n = v.len().max(1) as f64;
    let rms_z = (v.iter().map(|(e, s)| (e / s).powi(2)).sum::<f64>() / n).sqrt();
    let inside = v.iter().filter(|(e, s)| (e / s).abs() < 1.645).count();
    let rms_e = (v.iter().map(|(e, _)| e * e).sum::<f64>() / n).sqrt();
    let mean_sd = v.iter().map(|(_, s)| s).sum::<f64>() / n;
    format!(
        "error rms {:.2} %, stated sd mean {:.2} %, rms z {rms_z:.2}, |z| < 1.645 in {inside}/{}",
        100.0 * rms_e,
        100.0 * mean_sd,
        v.len()
    )
}

fn calsd(args: &Args) {
    let runs: Vec<_> = (0..args.flights)
        .into_par_iter()
        .map(|i| {
            let seed = args.seed + 1000 * i;
            let three = calibration(seed + 100, true).thrust?;
            let mut one = Capture::new(MASS).with_thrust(ThrustConfig::default());
            for s in simulate(&scenario(seed + 100, 90.0, true)).samples() {
                one.push(&s);
            }
            let one = one.thrust_calibration()?;
            Some((
                three,
                absolute(seed, three, 45.0)?,
                absolute(seed, one, 45.0)?,
            ))
        })
        .collect();
    let ok: Vec<_> = runs.iter().flatten().collect();
    println!(
        "calsd ({} unchanged flights, {} with a thrust calibration):",
        runs.len(),
        ok.len()
    );
    for (name, k) in [("before 45 s", 0), ("at the end", 1)] {
        let three: Vec<_> = ok.iter().map(|(_, a, _)| a[k]).collect();
        let one: Vec<_> = ok.iter().map(|(_, _, a)| a[k]).collect();
        println!("  three-flight calibration, {name}: {}", coverage(&three));
        println!("  one-flight calibration, {name}: {}", coverage(&one));
    }
    let taus: Vec<f64> = ok.iter().map(|(c, _, _)| c.between_var.sqrt()).collect();
    let mean_tau = taus.iter().sum::<f64>() / taus.len().max(1) as f64;
    println!(
        "  three-flight calibrations' pooled between-flight sd: mean {:.2} %",
        100.0 * mean_tau
    );
}

fn main() {
    let args = Args::parse();
    let run = |name: &str| args.case.as_deref().is_none_or(|c| c == name);
    if run("land127") {
        detection(&args, "land127", 0.127, true);
    }
    if run("warn55") {
        detection(&args, "warn55", 0.055, true);
    }
    if run("warn45") {
        // +45 g: +9.9 % of the mass, 0.094 in ln m, just above min_change
        detection(&args, "warn45", 0.045, true);
    }
    if run("near80") {
        detection(&args, "near80", 0.080, true);
    }
    if run("drag127") {
        detection(&args, "drag127", 0.127, false);
    }
    if run("quiet90") {
        quiet(&args, "quiet90", 50, 90.0);
    }
    if run("quiet600") {
        quiet(&args, "quiet600", 5, 600.0);
    }
    if run("loss") {
        loss(&args);
    }
    if run("calsd") {
        calsd(&args);
    }
}
