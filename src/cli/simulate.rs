//! `massest simulate`: the paper scenario as a flight log, truth in a sidecar.

use super::usage::{Axes, UsageError};
use anyhow::Context;
use massest::logs::simulated::write_flight;
use massest::logs::simulated::{write_dataflash, write_ulog};
use massest::mavlink::flight_log::LogOptions;
use massest::sim::{Mismatch, PayloadStep, Scenario, simulate};
use massest::units::MAX_MASS_KG;
use serde_json::json;
use std::io::BufWriter;
use std::path::PathBuf;

/// `massest simulate` flags.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Mass at take-off, kg.
    #[arg(long)]
    pub mass: f64,
    /// The log to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Flight time, s (the paper: 55).
    #[arg(long, default_value_t = 55.0)]
    pub duration: f64,
    /// Axes to manoeuvre on.
    #[arg(long, value_enum, default_value_t = Axes::Roll)]
    pub axes: Axes,
    /// Time of a payload change, s into the flight.
    #[arg(long)]
    pub payload_at: Option<f64>,
    /// Mass of the payload change, kg (negative: dropped).
    #[arg(long, allow_negative_numbers = true)]
    pub payload_kg: Option<f64>,
    /// IMU rate, Hz.
    #[arg(long, default_value_t = 200.0)]
    pub rate: f64,
    /// Gyro bias, rad/s.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub gyro_bias: f64,
    /// Accelerometer bias, m/s^2.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub accel_bias: f64,
    /// Drag exponent gamma of the vehicle (lambda ~ m^gamma).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub drag_exponent: f64,
    /// Time on the ground before take-off and after landing, s.
    #[arg(long, default_value_t = 5.0)]
    pub ground_s: f64,
    /// Physics the estimator's model leaves out (docs/results.md): rotor
    /// drag growing with thrust, body drag, wind gusts, climb and sink.
    #[arg(long)]
    pub mismatch: bool,
    /// MAVLink version of the frames (tlog only).
    #[arg(long, default_value_t = 2)]
    pub mavlink: u8,
    /// The log to write: a MAVLink tlog, or the onboard log PX4 (ulog) or
    /// ArduPilot (dataflash) would write of the same flight.
    #[arg(long, value_enum, default_value_t = OutFormat::Tlog)]
    pub format: OutFormat,
}

/// `--format` of simulate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum OutFormat {
    /// MAVLink telemetry log.
    Tlog,
    /// PX4 ULog.
    Ulog,
    /// ArduPilot DataFlash (.bin).
    Dataflash,
}

fn usage(msg: String) -> anyhow::Error {
    UsageError(msg).into()
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if !(a.mass > 0.0 && a.mass <= MAX_MASS_KG) {
        return Err(usage(format!(
            "--mass {}: must be in (0, {MAX_MASS_KG}] kg",
            a.mass
        )));
    }
    if !(5.0..=3600.0).contains(&a.duration) {
        return Err(usage(format!(
            "--duration {}: must be in [5, 3600] s",
            a.duration
        )));
    }
    if !(20.0..=2000.0).contains(&a.rate) {
        return Err(usage(format!(
            "--rate {}: must be in [20, 2000] Hz",
            a.rate
        )));
    }
    if !(0.0..=600.0).contains(&a.ground_s) {
        return Err(usage(format!(
            "--ground-s {}: must be in [0, 600] s",
            a.ground_s
        )));
    }
    if massest::drag_law::check_gamma(a.drag_exponent).is_err() {
        return Err(usage(format!(
            "--drag-exponent {}: must be in {}",
            a.drag_exponent,
            massest::drag_law::GAMMA_RANGE
        )));
    }
    let version = match a.mavlink {
        1 => ::mavlink::MavlinkVersion::V1,
        2 => ::mavlink::MavlinkVersion::V2,
        v => return Err(usage(format!("--mavlink {v}: 1 or 2"))),
    };
    let payload = match (a.payload_at, a.payload_kg) {
        (None, None) => None,
        (Some(at_s), Some(kg))
            if (0.0..a.duration).contains(&at_s) && kg > -a.mass && kg.abs() <= MAX_MASS_KG =>
        {
            Some(PayloadStep { at_s, kg })
        }
        (Some(_), Some(_)) => {
            return Err(usage(
                "--payload-at must fall in the flight and --payload-kg leave a positive mass"
                    .into(),
            ));
        }
        _ => return Err(usage("--payload-at and --payload-kg go together".into())),
    };
    let mut s = Scenario::paper(a.mass, a.seed)
        .with_rate(a.rate)
        .with_duration(a.duration);
    s.pitch = a.axes == Axes::Both;
    s.payload = payload;
    s.gyro_bias = a.gyro_bias;
    s.accel_bias = a.accel_bias;
    s.gamma = a.drag_exponent;
    if a.mismatch {
        s.mismatch = Mismatch::test_vehicle();
    }
    let flight = simulate(&s);
    let opts = LogOptions {
        ground_s: a.ground_s,
        version,
        ..LogOptions::default()
    };
    let file =
        std::fs::File::create(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let w = BufWriter::new(file);
    let takeoff_s = match a.format {
        OutFormat::Tlog => write_flight(w, &s, &flight, &opts),
        OutFormat::Ulog => write_ulog(w, &s, &flight, &opts),
        OutFormat::Dataflash => write_dataflash(w, &s, &flight, &opts),
    }
    .with_context(|| format!("writing {}", a.out.display()))?;
    let sidecar = PathBuf::from(format!("{}.json", a.out.display()));
    let truth = json!({
        "generator": "massest simulate",
        "scenario": "paper (shared spec paper-scenario.md)",
        "mass_kg": a.mass,
        "payload": payload.map(|p| json!({"at_s": p.at_s, "kg": p.kg, "at_log_s": takeoff_s + p.at_s})),
        "final_mass_kg": s.mass_at(a.duration),
        "lambda1_ns_m": s.lambda1,
        "nominal_mass_kg": s.nominal_mass,
        "drag_exponent": s.gamma,
        "ratio_at_start": s.ratio_for(s.mass),
        "ratio_at_end": s.ratio_for(s.mass_at(a.duration)),
        "rate_hz": a.rate,
        "duration_s": a.duration,
        "ground_s": a.ground_s,
        "takeoff_log_s": takeoff_s,
        "axes": if s.pitch { "both" } else { "roll" },
        "gyro_bias_rad_s": a.gyro_bias,
        "accel_bias_m_s2": a.accel_bias,
        "seed": a.seed,
        "format": format!("{:?}", a.format).to_lowercase(),
        "mavlink": (a.format == OutFormat::Tlog).then_some(a.mavlink),
        "mismatch": a.mismatch.then_some(s.mismatch),
    });
    std::fs::write(&sidecar, serde_json::to_string_pretty(&truth)? + "\n")
        .with_context(|| format!("writing {}", sidecar.display()))?;
    println!(
        "wrote {} ({}, {:.0} s flight at {:.3} kg{}, {} Hz, {} axes) and {}",
        a.out.display(),
        format!("{:?}", a.format).to_lowercase(),
        a.duration,
        a.mass,
        payload.map_or(String::new(), |p| format!(
            ", {:+.3} kg at {:.1} s",
            p.kg, p.at_s
        )),
        a.rate,
        if s.pitch { "roll and pitch" } else { "roll" },
        sidecar.display()
    );
    Ok(())
}
