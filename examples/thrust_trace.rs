//! `cargo run --release --example thrust_trace -- [--context N] [--all] [LOG...]`:
//! the thrust channel's tracker on each log's flight samples (by default
//! the sixteen real flights in `../shared/data/real-flight-logs/`), with
//! the blocks around every change it decides: time since the segment's
//! start and before its end, specific force, collective command, voltage,
//! the climb rate the tracker integrates, body rates, the gate's share of
//! saturated and aggressive samples, `y` and the scan. What a false change
//! on a real flight is made of (`--all` prints every block).

#[path = "common/real_logs.rs"]
mod real_logs;
#[path = "common/thrust_cfg.rs"]
mod thrust_cfg;
use massest::estimate::thrust::{ThrustOutput, ThrustTracker};
use massest::ingest::read_log;
use massest::sample::{FlightSample, Input};
use massest::settings;
use std::path::PathBuf;
use thrust_cfg::config;

struct Row {
    seg: usize,
    seg_start: f64,
    out: ThrustOutput,
    rate_max: f64,
    collective: f64,
}

fn main() -> anyhow::Result<()> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let all = take_flag(&mut args, "--all");
    let context = take_value(&mut args, "--context").unwrap_or(6);
    let mut files: Vec<PathBuf> = args.iter().map(PathBuf::from).collect();
    if files.is_empty() {
        files = real_logs::real_logs()?;
    }
    let c = settings::defaults();
    let reader = settings::reader(&c);
    for path in files {
        let bytes = std::fs::read(&path)?;
        let mut samples: Vec<FlightSample> = Vec::new();
        let st = read_log(&bytes[..], &reader, |i| {
            if let Input::Sample(s) = i {
                samples.extend(s.with_fill());
            }
        })?;
        let rows = trace(&samples)?;
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
        println!(
            "## {} ({} samples, {} blocks, curve {:?})",
            name.unwrap_or_default(),
            samples.len(),
            rows.len(),
            st.vertical.curve
        );
        print_rows(&rows, &samples, context, all);
    }
    Ok(())
}

fn trace(samples: &[FlightSample]) -> anyhow::Result<Vec<Row>> {
    let mut t = ThrustTracker::new(config()?)?;
    let mut rows = Vec::new();
    let (mut seg, mut seg_start) = (0usize, f64::NAN);
    let (mut rate_max, mut coll, mut n) = (0.0f64, 0.0, 0usize);
    for s in samples {
        if s.new_segment || seg_start.is_nan() {
            seg += 1;
            seg_start = s.sensor_s;
        }
        rate_max = s.axes.iter().fold(rate_max, |m, a| m.max(a.gyro.abs()));
        if let Some(v) = s.vertical {
            let o = v.outputs();
            coll += o.iter().map(|x| f64::from(*x)).sum::<f64>() / o.len().max(1) as f64;
            n += 1;
        }
        if let Some(out) = t.push(s) {
            rows.push(Row {
                seg,
                seg_start,
                out,
                rate_max,
                collective: coll / n.max(1) as f64,
            });
            (rate_max, coll, n) = (0.0, 0.0, 0);
        }
    }
    println!("gate: {:?}\nphase: {:?}", t.gate_counts(), t.phase_counts());
    Ok(rows)
}

fn print_rows(rows: &[Row], samples: &[FlightSample], context: usize, all: bool) {
    let seg_end = |seg: usize| {
        let mut k = 0;
        let mut end = f64::NAN;
        for s in samples {
            if s.new_segment || k == 0 {
                k += 1;
            }
            if k == seg {
                end = s.sensor_s;
            }
        }
        end
    };
    let ends: Vec<f64> = (1..=rows.last().map_or(0, |r| r.seg))
        .map(seg_end)
        .collect();
    println!(
        "{:>7} {:>3} {:>6} {:>6} {:>6} {:>6} {:>5} {:>5} {:>6} {:>7} {:>6} {:>6} {:>5} {:>5}",
        "end_s",
        "seg",
        "t_in",
        "t_left",
        "f_z",
        "coll",
        "V",
        "rate",
        "y",
        "rel",
        "sd",
        "stat",
        "rho",
        "beta"
    );
    let marks: Vec<usize> = rows
        .iter()
        .enumerate()
        .filter(|(_, r)| r.out.change.is_some() || r.out.imbalance_change)
        .map(|(i, _)| i)
        .collect();
    for (i, r) in rows.iter().enumerate() {
        let near = marks
            .iter()
            .any(|&m| i + 2 * context >= m && i <= m + context);
        if !(all || near) {
            continue;
        }
        let o = &r.out;
        let b = &o.block;
        let rel = o.relative_mass.map_or(f64::NAN, |g| g.mean);
        let stat = o.scan.map_or(f64::NAN, |s| s.shift.stat / s.threshold);
        let end = ends.get(r.seg - 1).copied().unwrap_or(f64::NAN);
        println!(
            "{:>7.1} {:>3} {:>6.1} {:>6.1} {:>6.2} {:>6.3} {:>5.2} {:>5.2} {:>6.3} {:>7.3} {:>6.4} {:>6.2} {:>5.2} {:>5.2}{}{}",
            b.end_s,
            r.seg,
            b.end_s - r.seg_start,
            end - b.end_s,
            b.specific_force,
            r.collective,
            b.voltage_v.unwrap_or(f64::NAN),
            r.rate_max,
            o.y,
            rel,
            o.noise.sd,
            stat,
            o.noise.rho,
            o.params.beta,
            o.change.map_or(String::new(), |c| format!(
                "  CHANGE at {:.1} {:+.3}",
                c.at_s,
                c.relative().mean
            )),
            if o.imbalance_change {
                o.imbalance.map_or(String::new(), |e| {
                    format!("  IMBALANCE motor {} loss {:+.2}", e.motor, e.loss_fraction)
                })
            } else {
                String::new()
            }
        );
    }
}

fn take_flag(args: &mut Vec<String>, name: &str) -> bool {
    let before = args.len();
    args.retain(|a| a != name);
    args.len() != before
}

fn take_value(args: &mut Vec<String>, name: &str) -> Option<usize> {
    let i = args.iter().position(|a| a == name)?;
    let v = args.get(i + 1)?.parse().ok();
    args.drain(i..(i + 2).min(args.len()));
    v
}
