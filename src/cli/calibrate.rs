//! `massest calibrate`: flights of known mass give the drag law per axis.

use super::{UsageError, settings};
use anyhow::Context;
use massest::calibrate::{CalibrateError, calibrate};
use std::io::BufReader;
use std::path::PathBuf;

/// `massest calibrate` flags.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A flight and its known mass, FILE.tlog:KG (repeatable).
    #[arg(long = "flight", required = true)]
    pub flights: Vec<String>,
    /// Fix the drag exponent instead of fitting it.
    #[arg(long, allow_negative_numbers = true)]
    pub drag_exponent: Option<f64>,
    /// The calibration to write.
    #[arg(long, default_value = "calibration.json")]
    pub out: PathBuf,
    /// Configuration file.
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// `FILE.tlog:KG`.
fn parse_flight(spec: &str) -> anyhow::Result<(PathBuf, f64)> {
    let (file, kg) = spec
        .rsplit_once(':')
        .ok_or_else(|| UsageError(format!("--flight {spec}: expected FILE.tlog:KG")))?;
    let kg: f64 = kg
        .parse()
        .map_err(|_| UsageError(format!("--flight {spec}: {kg} is not a mass in kg")))?;
    if !(kg > 0.0 && kg <= 100.0) {
        return Err(UsageError(format!("--flight {spec}: mass must be in (0, 100] kg")).into());
    }
    Ok((PathBuf::from(file), kg))
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let cfg = settings::load(a.config.as_deref())?;
    if a.flights.is_empty() {
        return Err(UsageError("at least one --flight FILE.tlog:KG".into()).into());
    }
    if let Some(g) = a
        .drag_exponent
        .filter(|g| massest::drag_law::check_gamma(*g).is_err())
    {
        return Err(UsageError(format!(
            "--drag-exponent {g}: must be in {}",
            massest::drag_law::GAMMA_RANGE
        ))
        .into());
    }
    let mut flights = Vec::new();
    for spec in &a.flights {
        let (path, kg) = parse_flight(spec)?;
        let f =
            std::fs::File::open(&path).with_context(|| format!("opening {}", path.display()))?;
        flights.push((path.display().to_string(), kg, BufReader::new(f)));
    }
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let ccfg = settings::calibrate(&cfg, a.drag_exponent);
    let cal =
        calibrate(flights, &ccfg, &massest::settings::driver(&cfg), now).map_err(|e| match e {
            CalibrateError::Io { .. } => anyhow::Error::new(e),
            other => anyhow::anyhow!("calibration failed: {other}"),
        })?;
    cal.save(&a.out)
        .with_context(|| format!("writing {}", a.out.display()))?;
    println!("calibration written to {}", a.out.display());
    for s in &cal.sources {
        let ratios: Vec<String> = s
            .ratio
            .iter()
            .map(|(k, v)| format!("{k} a = {:.4} +- {:.4} 1/s", v[0], v[1]))
            .collect();
        println!(
            "  {} at {:.3} kg: {} ({} samples)",
            s.file,
            s.mass_kg,
            ratios.join(", "),
            s.samples
        );
    }
    for (axis, c) in &cal.axes {
        println!(
            "  {axis:<5} lambda = {:.4} +- {:.4} N s/m at {:.3} kg",
            c.lambda_ns_m, c.lambda_sd, c.law.m_ref
        );
    }
    println!(
        "  drag exponent gamma = {:.3}{}",
        cal.gamma,
        if cal.gamma_fitted {
            format!(" +- {:.3} (fitted)", cal.gamma_sd)
        } else {
            " (given)".into()
        }
    );
    Ok(())
}
