//! `massest simulate`: the paper scenario as a flight log, truth in a sidecar.

use super::usage::{Axes, UsageError};
use anyhow::Context;
use massest::logs::simulated::write_flight;
use massest::logs::simulated::{write_dataflash, write_ulog};
use massest::mavlink::flight_log::LogOptions;
use massest::sim::motors::Frame;
use massest::sim::{
    Mismatch, PayloadStep, Scenario, ThrustLoss, VerticalScenario, VerticalTruth,
    simulate_with_truth,
};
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
    /// Leave out the vertical (thrust) channel: motors, battery, body-z
    /// specific force (the lateral axes are the same either way).
    #[arg(long)]
    pub no_thrust: bool,
    /// Motors on the frame: 4, 6 or 8.
    #[arg(long, default_value_t = 4)]
    pub motors: usize,
    /// Climbs and descents of a few metres every 25 to 45 s (long flights).
    #[arg(long)]
    pub climbs: bool,
    /// Time a motor loses part of its thrust (a damaged propeller), s into the flight.
    #[arg(long)]
    pub thrust_loss_at: Option<f64>,
    /// Share of that motor's thrust lost, 0 to 1.
    #[arg(long, default_value_t = 0.4)]
    pub thrust_loss_frac: f64,
    /// The motor that loses it, 1 to the motor count.
    #[arg(long, default_value_t = 1)]
    pub thrust_loss_motor: usize,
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
    s.vertical = vertical_scenario(&a, s.nominal_mass, s.mass.max(s.mass_at(a.duration)))?;
    let (flight, vertical_truth) = simulate_with_truth(&s);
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
        "vertical": s.vertical.zip(vertical_truth.as_ref()).map(|(v, t)| vertical_json(&v, t, takeoff_s)),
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

/// The vertical channel the flags ask for, checked; None with `--no-thrust`.
fn vertical_scenario(
    a: &Args,
    nominal_mass: f64,
    heaviest_kg: f64,
) -> anyhow::Result<Option<VerticalScenario>> {
    if a.no_thrust {
        if a.thrust_loss_at.is_some() || a.climbs {
            return Err(usage(
                "--thrust-loss-at and --climbs need the thrust channel (no --no-thrust)".into(),
            ));
        }
        return Ok(None);
    }
    let Some(frame) = Frame::with_motors(a.motors) else {
        return Err(usage(format!("--motors {}: 4, 6 or 8", a.motors)));
    };
    let mut v = VerticalScenario::quad(nominal_mass);
    v.frame = frame;
    v.profile.climbs = a.climbs;
    if heaviest_kg > v.max_mass_kg() {
        return Err(usage(format!(
            "the simulated vehicle lifts at most {:.3} kg with the thrust channel on: \
             lighter --mass/--payload-kg, or --no-thrust",
            v.max_mass_kg()
        )));
    }
    if let Some(at_s) = a.thrust_loss_at {
        if !(0.0..a.duration).contains(&at_s) {
            return Err(usage(format!(
                "--thrust-loss-at {at_s}: must fall in the flight"
            )));
        }
        if !(a.thrust_loss_frac > 0.0 && a.thrust_loss_frac < 1.0) {
            return Err(usage(format!(
                "--thrust-loss-frac {}: must be in (0, 1)",
                a.thrust_loss_frac
            )));
        }
        if !(1..=a.motors).contains(&a.thrust_loss_motor) {
            return Err(usage(format!(
                "--thrust-loss-motor {}: must be 1 to {}",
                a.thrust_loss_motor, a.motors
            )));
        }
        v.thrust_loss = Some(ThrustLoss {
            at_s,
            motor: a.thrust_loss_motor - 1,
            fraction: a.thrust_loss_frac,
        });
    }
    Ok(Some(v))
}

/// The vertical channel's truth for the sidecar.
fn vertical_json(v: &VerticalScenario, t: &VerticalTruth, takeoff_s: f64) -> serde_json::Value {
    let first = |x: &[f64]| x.first().copied();
    let last = |x: &[f64]| x.last().copied();
    json!({
        "motors": v.frame.motor_count(),
        "reported_curve": v.curve,
        "true_curve": t.true_curve,
        "max_thrust_n": v.max_thrust_n,
        "motor_max_n": t.motor_max_n,
        "hover_start": t.hover_start,
        "hover_end": t.hover_end,
        "hover_estimate_end": last(&t.hover_estimate),
        "voltage_start_v": first(&t.voltage_v),
        "voltage_end_v": last(&t.voltage_v),
        "climbs": v.profile.climbs,
        "hold_m": v.profile.hold_m,
        "thrust_loss": v.thrust_loss.map(|l| json!({
            "at_s": l.at_s,
            "at_log_s": takeoff_s + l.at_s,
            "motor": l.motor + 1,
            "fraction": l.fraction,
        })),
        "scenario": v,
    })
}
