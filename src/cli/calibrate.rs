//! `massest calibrate`: flights of known mass give the drag law per axis.

use super::settings;
use super::usage::UsageError;
use anyhow::Context;
use massest::calibrate::CalibrateError;
use massest::calibrate_logs::calibrate;
use massest::units::MAX_MASS_KG;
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
    if file.is_empty() || kg.is_empty() {
        return Err(UsageError(format!(
            "--flight {spec}: expected FILE.tlog:KG, e.g. --flight ref.tlog:0.455 (the {} is missing)",
            if file.is_empty() { "file" } else { "mass" }
        ))
        .into());
    }
    let kg: f64 = kg
        .parse()
        .map_err(|_| UsageError(format!("--flight {spec}: \"{kg}\" is not a mass in kg")))?;
    if !(kg > 0.0 && kg <= MAX_MASS_KG) {
        return Err(UsageError(format!(
            "--flight {spec}: mass must be in (0, {MAX_MASS_KG}] kg"
        ))
        .into());
    }
    Ok((PathBuf::from(file), kg))
}

/// The same log given twice (by path, or the same bytes under another
/// name) would count one flight's data twice and shrink the stated sd.
fn refuse_twice(
    path: &std::path::Path,
    spec: &str,
    seen: &mut Vec<(PathBuf, String, u64, u64)>,
) -> anyhow::Result<()> {
    // a missing file is reported where it is opened
    let Ok((len, digest)) = digest(path) else {
        return Ok(());
    };
    let canon = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    if let Some((_, first, _, _)) = seen
        .iter()
        .find(|(c, _, l, d)| *c == canon || (*l == len && *d == digest))
    {
        return Err(UsageError(format!(
            "--flight {spec}: the same log as --flight {first}; each calibration flight counts once"
        ))
        .into());
    }
    seen.push((canon, spec.to_string(), len, digest));
    Ok(())
}

/// The file's length and 64-bit FNV-1a digest (to recognise the same
/// bytes under two names), read in chunks.
fn digest(path: &std::path::Path) -> std::io::Result<(u64, u64)> {
    use std::io::Read;
    let mut f = std::fs::File::open(path)?;
    let mut buf = vec![0u8; 1 << 16];
    let (mut len, mut h) = (0u64, 0xcbf2_9ce4_8422_2325u64);
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            return Ok((len, h));
        }
        len += n as u64;
        h = buf[..n]
            .iter()
            .fold(h, |h, b| (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3));
    }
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
    let mut seen: Vec<(PathBuf, String, u64, u64)> = Vec::new();
    for spec in &a.flights {
        let (path, kg) = parse_flight(spec)?;
        refuse_twice(&path, spec, &mut seen)?;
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
            if a.drag_exponent.is_some() {
                " (given)".into()
            } else {
                " (default: estimator.drag_exponent; fitted only from two or more masses)".into()
            }
        }
    );
    Ok(())
}
