//! `cargo run --release --example thrust_inputs -- [LOG...]`: which thrust
//! channel inputs massest reads from each log (by default the sixteen real
//! flights in `../shared/data/real-flight-logs/`): the thrust source
//! (motor outputs as PWMs or fractions, or a collective demand), the
//! battery message, the motor count, the PWM range and where it came from,
//! the share of flight samples that carry a vertical sample, and the
//! climb rate's message. A
//! markdown table on stdout (docs/thrust-inputs.md is its output).

#[path = "common/real_logs.rs"]
mod real_logs;
use massest::ingest::{LogStats, read_log};
use massest::settings;
use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let mut files: Vec<PathBuf> = std::env::args().skip(1).map(PathBuf::from).collect();
    if files.is_empty() {
        files = real_logs::real_logs()?;
    }
    // the lowest IMU rate floor the configuration takes: most ArduCopter logs are 25 Hz
    let mut c = settings::defaults();
    c.input.min_rate_hz = 20.0;
    let cfg = settings::reader(&c);
    println!(
        "| file | thrust source | battery | motors | PWM range us (from) | curve expo, spin | flight samples | with vertical | stale | armed IMU samples with a command | records dropped (outputs, demand, battery) | mean command | PX4 hover estimate | climb rate (samples with one) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for path in files {
        let bytes = std::fs::read(&path)?;
        let st = read_log(&bytes[..], &cfg, |_| {})?;
        println!("{}", row(&path, &st));
    }
    Ok(())
}

fn row(path: &std::path::Path, st: &LogStats) -> String {
    let v = &st.vertical;
    let c = &v.counters;
    let name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let json = |x: &dyn SnakeName| x.text();
    let source = match (v.motors, v.demand) {
        (Some(m), Some(d)) => format!("motors ({}); demand {} unused", json(&m), json(&d)),
        (Some(m), None) => format!("motors ({})", json(&m)),
        (None, Some(d)) => format!("demand ({})", json(&d)),
        (None, None) => "none".to_string(),
    };
    let flight = st.samples.used;
    let share = if flight > 0 {
        format!("{:.1} %", 100.0 * c.samples as f64 / flight as f64)
    } else {
        "-".to_string()
    };
    let (lo, hi, from) = v.pwm_range;
    let range = match v.motors {
        Some(massest::thrust_inputs::OutputUnit::Pwm) => {
            format!("{lo:.0}..{hi:.0} ({})", json(&from))
        }
        _ => "-".to_string(),
    };
    let armed = if c.armed_imu > 0 {
        format!(
            "{} of {} ({:.1} %)",
            c.armed_with_command,
            c.armed_imu,
            100.0 * c.armed_with_command as f64 / c.armed_imu as f64
        )
    } else {
        "-".to_string()
    };
    let opt = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{x:.3}"));
    format!(
        "| `{name}` | {source} | {} | {} | {range} | {:.2}, {:.2}..{:.2} | {flight} | {} ({share}) | {} | {armed} | {}, {}, {} | {} | {} | {} ({}) |",
        v.battery.map_or("none".to_string(), |b| json(&b)),
        v.motor_count.map_or("-".to_string(), |n| n.to_string()),
        v.curve.expo,
        v.curve.spin_min,
        v.curve.spin_max,
        c.samples,
        c.stale + c.none,
        c.bad_outputs,
        c.bad_demand,
        c.bad_battery,
        opt(v.mean_collective),
        opt(v.mean_hover_thrust),
        v.climb.map_or("none".to_string(), |s| json(&s)),
        c.climb_samples,
    )
}

/// A serde enum's snake-case name.
trait SnakeName {
    fn text(&self) -> String;
}

impl<T: serde::Serialize> SnakeName for T {
    fn text(&self) -> String {
        serde_json::to_value(self)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default()
    }
}
