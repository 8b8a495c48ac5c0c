//! `massest replay`: the daemon's pipeline over logs, as fast as possible,
//! several files in parallel; time series, summary, plot and progress.

use super::plot::{self, Panel, Truth};
use super::settings;
use super::usage::UsageError;
use anyhow::Context;
use clap::ValueEnum;
use indicatif::{ProgressBar, ProgressStyle};
use massest::calibration::Calibration;
use massest::replay::{LogRange, ReplayConfig, Row, Summary, replay};
use rayon::prelude::*;
use std::io::{IsTerminal, Read, Write};
use std::path::{Path, PathBuf};

/// Time-series format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Comma-separated, one header line.
    Csv,
    /// One JSON object a line.
    Jsonl,
}

/// `massest replay` flags.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Logs.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Calibration (else calibration.path of the configuration).
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Time-series format (csv when not given); without --out the time
    /// series goes to standard output.
    #[arg(long, value_enum)]
    pub format: Option<Format>,
    /// Write the time series here ("-": standard output; the per-file
    /// report then goes to standard error). Never one of the inputs.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write an SVG plot here.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Write the summary (an object for one file, an array for several).
    #[arg(long)]
    pub summary_json: Option<PathBuf>,
    /// Configuration file.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Replay from this log time on, s (`t_s`, as in the outputs): the IMU
    /// samples before are dropped, as if the log were cut there.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub from: Option<f64>,
    /// Replay up to this log time, s.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub to: Option<f64>,
}

/// The part of the logs `--from` and `--to` ask for; a usage error for a
/// negative or non-finite time, or `--from` not before `--to`.
fn range(from: Option<f64>, to: Option<f64>) -> Result<Option<LogRange>, UsageError> {
    for (flag, v) in [("--from", from), ("--to", to)] {
        if let Some(v) = v.filter(|v| !v.is_finite() || *v < 0.0) {
            return Err(UsageError(format!(
                "{flag} {v}: a log time in seconds, 0 or more"
            )));
        }
    }
    match (from, to) {
        (None, None) => Ok(None),
        (Some(f), Some(t)) if f >= t => Err(UsageError(format!(
            "--from {f} is not before --to {t}: nothing to replay"
        ))),
        (f, t) => Ok(Some(LogRange {
            from_s: f.unwrap_or(0.0),
            to_s: t,
        })),
    }
}

/// A reader that moves a progress bar.
struct Counting<R> {
    inner: R,
    bar: ProgressBar,
}

impl<R: Read> Read for Counting<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.bar.inc(n as u64);
        Ok(n)
    }
}

fn load_calibration(flag: Option<&Path>, configured: &str) -> anyhow::Result<Option<Calibration>> {
    match flag {
        Some(p) => Ok(Some(Calibration::load(p)?)),
        None if configured.is_empty() => Ok(None),
        None => match Calibration::load(Path::new(configured)) {
            Ok(c) => Ok(Some(c)),
            Err(e) => {
                tracing::warn!("configured calibration not used: {e}");
                eprintln!("massest: configured calibration not used: {e}");
                Ok(None)
            }
        },
    }
}

fn one(
    path: &Path,
    cfg: &ReplayConfig,
    cal: Option<&Calibration>,
    bar: &ProgressBar,
) -> anyhow::Result<(Vec<Row>, Summary)> {
    let f = std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let reader = Counting {
        inner: std::io::BufReader::with_capacity(1 << 16, f),
        bar: bar.clone(),
    };
    let mut rows = Vec::new();
    let summary = replay(reader, &path.display().to_string(), cfg, cal, |r| {
        rows.push(r.clone())
    })
    .with_context(|| format!("reading {}", path.display()))?;
    Ok((rows, summary))
}

fn csv_cell(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x:.6}"))
}

/// Where the time series goes.
enum Sink {
    Stdout,
    File(PathBuf),
}

impl Sink {
    fn name(&self) -> String {
        match self {
            Sink::Stdout => "standard output".into(),
            Sink::File(p) => p.display().to_string(),
        }
    }
}

/// Refuses an output that is one of the inputs (it would be overwritten).
fn check_not_an_input(flag: &str, out: &Path, inputs: &[PathBuf]) -> Result<(), UsageError> {
    let canon = |p: &Path| std::fs::canonicalize(p).ok();
    let out_c = canon(out);
    for i in inputs {
        let same = i == out || (out_c.is_some() && canon(i) == out_c);
        if same {
            return Err(UsageError(format!(
                "{flag} {}: that is one of the input logs; it would be overwritten (write the output elsewhere)",
                out.display()
            )));
        }
    }
    Ok(())
}

fn write_rows(
    sink: &Sink,
    format: Format,
    results: &[(PathBuf, Vec<Row>, Summary)],
) -> anyhow::Result<()> {
    let out: Box<dyn Write> = match sink {
        Sink::Stdout => Box::new(std::io::stdout().lock()),
        Sink::File(path) => Box::new(
            std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?,
        ),
    };
    let mut w = std::io::BufWriter::new(out);
    if format == Format::Csv {
        writeln!(
            w,
            "file,t_s,mass_kg,mass_sd_kg,change_kg,mass_ekf_kg,a_roll,a_roll_sd,a_pitch,a_pitch_sd,rel_sd,alerts"
        )?;
    }
    for (file, rows, _) in results {
        for r in rows {
            match format {
                Format::Csv => writeln!(
                    w,
                    "{},{:.3},{},{},{},{},{},{},{},{},{},\"{}\"",
                    file.display(),
                    r.t_s,
                    csv_cell(r.mass_kg),
                    csv_cell(r.mass_sd_kg),
                    csv_cell(r.change_kg),
                    csv_cell(r.mass_ekf_kg),
                    csv_cell(r.a_roll),
                    csv_cell(r.a_roll_sd),
                    csv_cell(r.a_pitch),
                    csv_cell(r.a_pitch_sd),
                    csv_cell(r.rel_sd),
                    r.alerts.replace('"', "'")
                )?,
                Format::Jsonl => {
                    let mut v = serde_json::to_value(r)?;
                    v["file"] = serde_json::Value::String(file.display().to_string());
                    writeln!(w, "{v}")?;
                }
            }
        }
    }
    w.flush()
        .with_context(|| format!("writing {}", sink.name()))?;
    Ok(())
}

fn describe(s: &Summary, truth: Option<Truth>) -> String {
    let mut out = format!(
        "{} ({}): {} ({})\n",
        s.file,
        s.format_name(),
        s.status.name(),
        s.note
    );
    out += &format!(
        "  records {} read, {} corrupt stretch(es), {} unknown",
        s.messages.read, s.messages.corrupt, s.messages.unknown_id
    );
    if s.messages.dropouts > 0 {
        out += &format!(", {} logger dropout(s)", s.messages.dropouts);
    }
    out += &format!("; samples {} used", s.samples.used);
    if let Some(hz) = s.imu_rate_hz {
        out += &format!(", IMU {hz:.1} Hz");
    }
    out.push('\n');
    if let (Some(m), Some(sd)) = (s.mass_kg, s.mass_sd_kg) {
        out += &format!("  mass {m:.4} +- {sd:.4} kg ({})", s.method);
        if let Some(c) = s.payload_change_kg {
            out += &if c >= 0.0 {
                format!(", {c:.4} kg heavier than calibrated")
            } else {
                format!(", {:.4} kg lighter than calibrated", -c)
            };
        }
        if let Some(t) = truth {
            out += &format!(", truth {:.4} kg", t.at(f64::INFINITY));
        }
        out.push('\n');
    } else if let Some(e) = s.estimates.get(s.method.as_str()) {
        for (axis, [a, sd]) in &e.ratio {
            out += &format!("  {axis} a = {a:.4} +- {sd:.4} 1/s\n");
        }
        for (axis, why) in &e.no_ratio {
            out += &format!("  {axis}: no ratio: {why}\n");
        }
    }
    for n in &s.notes {
        out += &format!("  note: {n}\n");
    }
    for a in &s.alerts {
        out += &format!("  {:>7.1} s {:?} {}\n", a.t_s, a.severity, a.text);
    }
    out
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if a.files.is_empty() {
        return Err(UsageError("replay needs at least one FILE.tlog".into()).into());
    }
    let sink = match a.out.as_deref() {
        Some(p) if p == Path::new("-") => Some(Sink::Stdout),
        Some(p) => Some(Sink::File(p.to_path_buf())),
        // --format alone: the time series to standard output
        None => a.format.map(|_| Sink::Stdout),
    };
    let format = a.format.unwrap_or(Format::Csv);
    for (flag, p) in [
        ("--out", a.out.as_deref()),
        ("--plot", a.plot.as_deref()),
        ("--summary-json", a.summary_json.as_deref()),
    ] {
        if let Some(p) = p.filter(|p| *p != Path::new("-")) {
            check_not_an_input(flag, p, &a.files)?;
        }
    }
    let range = range(a.from, a.to)?;
    let cfg = settings::load(a.config.as_deref())?;
    let cal = load_calibration(a.calibration.as_deref(), &cfg.calibration.path)?;
    let mut rcfg = settings::replay(&cfg);
    rcfg.reader.range = range;
    let total: u64 = a
        .files
        .iter()
        .filter_map(|f| std::fs::metadata(f).ok())
        .map(|m| m.len())
        .sum();
    let bar = if std::io::stderr().is_terminal() {
        let b = ProgressBar::new(total);
        if let Ok(style) =
            ProgressStyle::with_template("{bar:40} {bytes}/{total_bytes} {bytes_per_sec} {eta}")
        {
            b.set_style(style);
        }
        b
    } else {
        ProgressBar::hidden()
    };
    // every file is reported, those that could not be read too
    let results: Vec<(PathBuf, Vec<Row>, Summary)> = a
        .files
        .par_iter()
        .map(|f| match one(f, &rcfg, cal.as_ref(), &bar) {
            Ok((rows, s)) => (f.clone(), rows, s),
            Err(e) => (
                f.clone(),
                Vec::new(),
                Summary::unreadable(&f.display().to_string(), format!("{e:#}")),
            ),
        })
        .collect();
    bar.finish_and_clear();
    let to_stdout = matches!(sink, Some(Sink::Stdout));
    for (f, _, s) in &results {
        let text = describe(s, Truth::of_log(f));
        if to_stdout {
            eprint!("{text}");
        } else {
            print!("{text}");
        }
    }
    if let Some(sink) = &sink {
        write_rows(sink, format, &results)?;
    }
    if let Some(p) = &a.plot {
        let panels: Vec<Panel<'_>> = results
            .iter()
            .map(|(f, rows, s)| Panel {
                name: f.file_name().map_or_else(
                    || f.display().to_string(),
                    |n| n.to_string_lossy().into_owned(),
                ),
                rows,
                summary: s,
                truth: Truth::of_log(f),
                limit_kg: Some(cfg.alerts.max_mass_kg),
            })
            .collect();
        plot::draw(p, &panels)?;
    }
    if let Some(p) = &a.summary_json {
        let summaries: Vec<&Summary> = results.iter().map(|(_, _, s)| s).collect();
        let text = if summaries.len() == 1 {
            serde_json::to_string_pretty(summaries[0])?
        } else {
            serde_json::to_string_pretty(&summaries)?
        };
        std::fs::write(p, text + "\n").with_context(|| format!("writing {}", p.display()))?;
    }
    let failed: Vec<&str> = results
        .iter()
        .filter(|(_, _, s)| s.failed())
        .map(|(_, _, s)| s.file.as_str())
        .collect();
    if !failed.is_empty() {
        anyhow::bail!(
            "{} of {} file(s) could not be replayed: {}",
            failed.len(),
            results.len(),
            failed.join(", ")
        );
    }
    Ok(())
}
