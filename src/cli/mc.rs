//! `massest mc`: runs the Monte Carlo, prints the tables, writes the JSON.

use super::usage::{Axes, UsageError};
use anyhow::Context;
use massest::estimate::Method;
use massest::mc::{self, MASSES, McConfig, McResult, worst_pair_rmse};
use massest::signal::decimate::Decimation;
use std::path::PathBuf;

/// `massest mc` flags.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Runs (one dataset per mass each).
    #[arg(long, default_value_t = 100)]
    pub runs: usize,
    /// Base seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Axes to fly and fuse.
    #[arg(long, value_enum, default_value_t = Axes::Roll)]
    pub axes: Axes,
    /// Gyro bias left uncorrected in the data, rad/s.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub gyro_bias: f64,
    /// Drag exponent gamma of the simulated vehicle (0 = the paper's law).
    #[arg(long, default_value_t = 0.0)]
    pub drag_exponent: f64,
    /// Sample rate of the simulated IMU, Hz (the paper: 200).
    #[arg(long, default_value_t = 200.0)]
    pub rate: f64,
    /// Log the flight at this rate, Hz: the vehicle senses and controls at
    /// --rate, the estimator gets the log (a whole divisor of --rate).
    #[arg(long)]
    pub log_rate: Option<f64>,
    /// Decimate to --log-rate by keeping every n-th sample, without the
    /// anti-alias boxcar (the mean of the n samples).
    #[arg(long, requires = "log_rate")]
    pub plain_decimation: bool,
    /// Window lengths for the sliding-window study, s (e.g. 10,20,30,55).
    #[arg(long, value_delimiter = ',')]
    pub windows: Vec<f64>,
    /// Write the tables as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if a.runs == 0 || a.runs > 100_000 {
        return Err(UsageError(format!("--runs {} outside 1..=100000", a.runs)).into());
    }
    if !a.gyro_bias.is_finite() || a.gyro_bias.abs() > 1.0 {
        return Err(
            UsageError(format!("--gyro-bias {} outside [-1, 1] rad/s", a.gyro_bias)).into(),
        );
    }
    if !(a.rate.is_finite() && (20.0..=2000.0).contains(&a.rate)) {
        return Err(UsageError(format!(
            "--rate {}: must be in [20, 2000] Hz (the simulated IMU's sample rate)",
            a.rate
        ))
        .into());
    }
    if let Some(hz) = a.log_rate {
        let r = massest::mc::decimation_factor(a.rate, hz);
        if !(hz.is_finite() && hz >= 20.0 && hz <= a.rate)
            || (a.rate / hz - r as f64).abs() > 1e-9 * r as f64
        {
            return Err(UsageError(format!(
                "--log-rate {hz}: must be at least 20 Hz and a whole divisor of --rate {}",
                a.rate
            ))
            .into());
        }
    }
    if massest::drag_law::check_gamma(a.drag_exponent).is_err() {
        return Err(UsageError(format!(
            "--drag-exponent {} outside {}",
            a.drag_exponent,
            massest::drag_law::GAMMA_RANGE
        ))
        .into());
    }
    if let Some(w) = a
        .windows
        .iter()
        .find(|w| !(w.is_finite() && **w >= 2.0 && **w <= 55.0))
    {
        return Err(UsageError(format!("--windows {w} outside 2..=55 s")).into());
    }
    let cfg = McConfig {
        runs: a.runs,
        seed: a.seed,
        both_axes: a.axes == Axes::Both,
        gyro_bias: a.gyro_bias,
        drag_exponent: a.drag_exponent,
        rate_hz: a.rate,
        log_rate: a.log_rate.map(|hz| {
            let how = if a.plain_decimation {
                Decimation::Plain
            } else {
                Decimation::Averaged
            };
            (hz, how)
        }),
        windows_s: a.windows,
        methods: Method::ALL.to_vec(),
    };
    let r = mc::run(&cfg);
    print!("{}", render(&r));
    if let Some(path) = a.json {
        let text = serde_json::to_string_pretty(&r)?;
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

fn g(m: f64) -> String {
    format!("{}", (m * 1000.0).round() as i64)
}

/// The tables as text.
pub fn render(r: &McResult) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "massest mc: {} runs, seed {}, axes {}, {} Hz{}, gyro bias {} rad/s, drag exponent {}, {:.1} s",
        r.runs,
        r.seed,
        r.axes,
        r.rate_hz,
        match (r.log_rate_hz, r.decimation) {
            (Some(hz), Some(how)) => format!(" logged at {hz} Hz ({how})"),
            _ => String::new(),
        },
        r.gyro_bias,
        r.drag_exponent,
        r.elapsed_s
    );
    let names: Vec<&String> = r.methods.keys().collect();
    let _ = writeln!(
        s,
        "\nTable III: lambda1_hat mean +- sd (N s/m), and Table IV: RMSE"
    );
    let header = |first: &str| {
        std::iter::once(first.to_string())
            .chain(names.iter().map(|n| n.to_string()))
            .collect::<Vec<_>>()
    };
    let rows: Vec<Vec<String>> = MASSES
        .iter()
        .map(|&m| {
            std::iter::once(g(m))
                .chain(names.iter().map(|n| {
                    let t = &r.methods[*n].lambda1[&g(m)];
                    format!("{:.4} +- {:.4} ({:.4})", t.mean, t.sd, t.rmse)
                }))
                .collect()
        })
        .collect();
    s += &table(&header("mass [g]"), &rows);
    let _ = writeln!(s, "\nTable V: mass mean +- sd (g), and Table VI: RMSE (g)");
    let pairs: Vec<&String> = r.methods[names[0]].mass.keys().collect();
    let mut rows: Vec<Vec<String>> = pairs
        .iter()
        .map(|p| {
            std::iter::once(p.to_string())
                .chain(names.iter().map(|n| {
                    let t = &r.methods[*n].mass[*p];
                    format!(
                        "{:.1} +- {:.1} ({:.1})",
                        t.mean * 1e3,
                        t.sd * 1e3,
                        t.rmse * 1e3
                    )
                }))
                .collect()
        })
        .collect();
    rows.push(
        std::iter::once("worst RMSE".to_string())
            .chain(names.iter().map(|n| {
                let t = &r.methods[*n];
                format!("{:.1} g ({} failed)", worst_pair_rmse(t) * 1e3, t.failures)
            }))
            .collect(),
    );
    s += &table(&header("ref->cur"), &rows);
    let _ = writeln!(
        s,
        "paper (no controller): IV 7.7-10.5 g, EKF 8.0-11.7 g, LS 55.7-129.0 g; spec reference: IV 6.7-8.6 g"
    );
    for (method, per) in &r.windows {
        let _ = writeln!(
            s,
            "\nWindow study ({method}): current flight's last W seconds, reference 55 s"
        );
        for (w, pairs) in per {
            let worst = pairs.values().map(|t| t.rmse).fold(0.0, f64::max);
            let mean = pairs.values().map(|t| t.rmse).sum::<f64>() / pairs.len().max(1) as f64;
            let _ = writeln!(
                s,
                "  W = {w:>4} s: worst-pair RMSE {:.1} g, mean over pairs {:.1} g",
                worst * 1e3,
                mean * 1e3
            );
        }
    }
    for (method, d) in &r.drag_law {
        let _ = writeln!(
            s,
            "\nDrag law ({method}): true gamma {}, fitted {:.3} +- {:.3}",
            d.true_exponent, d.fitted_exponent.mean, d.fitted_exponent.sd
        );
        for (k, t) in &d.mass_510 {
            let _ = writeln!(
                s,
                "  510 g by {k:<20} {:.1} +- {:.1} g (RMSE {:.1} g)",
                t.mean * 1e3,
                t.sd * 1e3,
                t.rmse * 1e3
            );
        }
    }
    s
}

/// A text table whose columns are as wide as their widest cell (two
/// spaces between columns; the first left-aligned, the others right).
fn table(header: &[String], rows: &[Vec<String>]) -> String {
    use std::fmt::Write;
    let cols = header.len();
    let width: Vec<usize> = (0..cols)
        .map(|c| {
            std::iter::once(header)
                .chain(rows.iter().map(|r| r.as_slice()))
                .filter_map(|r| r.get(c))
                .map(|x| x.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    for r in std::iter::once(header).chain(rows.iter().map(|r| r.as_slice())) {
        for (c, cell) in r.iter().enumerate() {
            if c == 0 {
                let _ = write!(out, "{cell:<w$}", w = width[0]);
            } else {
                let _ = write!(out, "  {cell:>w$}", w = width[c]);
            }
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    /// GIVEN a cell wider than its header WHEN tabled THEN the column
    /// widens and cells stay apart.
    #[test]
    fn columns_are_as_wide_as_their_cells() {
        let h = vec!["m".to_string(), "iv".to_string()];
        let rows = vec![vec![
            "455".to_string(),
            "808.6880 +- 12.0000 (808.7)".to_string(),
        ]];
        let t = super::table(&h, &rows);
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines[0].len(), lines[1].len(), "{t}");
        assert!(lines[1].contains("455  808.6880"), "{t}");
    }
}
