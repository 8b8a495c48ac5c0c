//! The paper's Monte Carlo (Section IV): Tables III to VI for every method.
//!
//! In each run one dataset per mass is simulated with fresh noise and a
//! fresh reference; every method estimates the ratio on every axis. Then
//! `lambda1_hat = m a_hat` per mass (Tables III, IV) and, for the six
//! ordered pairs of different masses, the mass of one dataset from the
//! other as reference (Tables V, VI). Runs are independent and spread over
//! all cores. Extras beyond the paper: two axes fused by their variances,
//! a gyro bias left in the data, the drag exponent (with a law fitted from
//! two reference flights), and the mass error against window length.

use crate::drag_law::{DragLaw, MassEstimate, ReferenceFlight};
use crate::estimate::fuse::{Gaussian, fuse};
use crate::estimate::{Method, RatioEstimate, estimate_all};
use crate::sample::AxisSeries;
use crate::signal::decimate::{Decimation, decimate_axis};
use crate::sim::{Scenario, simulate};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;

/// The paper's three masses, kg.
pub const MASSES: [f64; 3] = [0.455, 0.510, 0.582];

/// What to run.
#[derive(Debug, Clone, PartialEq)]
pub struct McConfig {
    /// Runs.
    pub runs: usize,
    /// Base seed.
    pub seed: u64,
    /// Fly and fuse the pitch axis too.
    pub both_axes: bool,
    /// Gyro bias left in every dataset, rad/s.
    pub gyro_bias: f64,
    /// Drag exponent of the simulated vehicle.
    pub drag_exponent: f64,
    /// Sample rate, Hz (the paper: 200).
    pub rate_hz: f64,
    /// The rate the flight is logged at, Hz, and how (None: as flown):
    /// the vehicle senses and controls at `rate_hz`, the estimator gets
    /// every `rate_hz / log_rate_hz`-th sample (see [`crate::signal::decimate`]).
    pub log_rate: Option<(f64, Decimation)>,
    /// Window lengths for the window study, s (empty: none).
    pub windows_s: Vec<f64>,
    /// Methods to run.
    pub methods: Vec<Method>,
}

impl Default for McConfig {
    fn default() -> Self {
        Self {
            runs: 100,
            seed: 1,
            both_axes: false,
            gyro_bias: 0.0,
            drag_exponent: 0.0,
            rate_hz: 200.0,
            log_rate: None,
            windows_s: Vec::new(),
            methods: Method::ALL.to_vec(),
        }
    }
}

/// Mean, standard deviation and RMSE against the truth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stats {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation.
    pub sd: f64,
    /// Root mean square error against the truth.
    pub rmse: f64,
    /// Values that entered (failed estimates are left out and counted).
    pub n: usize,
}

impl Stats {
    /// Statistics of `values` against `truth`.
    pub fn of(values: &[f64], truth: f64) -> Self {
        let n = values.len();
        let nf = n.max(1) as f64;
        let mean = values.iter().sum::<f64>() / nf;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n.max(2) - 1) as f64;
        let mse = values.iter().map(|v| (v - truth).powi(2)).sum::<f64>() / nf;
        Self {
            mean,
            sd: var.sqrt(),
            rmse: mse.sqrt(),
            n,
        }
    }
}

/// Tables of one method.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MethodTables {
    /// Table III/IV: lambda1_hat per mass in grams, N s/m.
    pub lambda1: BTreeMap<String, Stats>,
    /// Table V/VI: mass per pair "ref->current" in grams, kg.
    pub mass: BTreeMap<String, Stats>,
    /// Estimates that failed with an error.
    pub failures: usize,
}

/// The drag-law study: one mass predicted from two references.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DragLawStudy {
    /// True exponent of the simulation.
    pub true_exponent: f64,
    /// Fitted exponent from the 455 g and 582 g flights.
    pub fitted_exponent: Stats,
    /// The 510 g flight's mass: the paper law from either reference and the fitted law.
    pub mass_510: BTreeMap<String, Stats>,
}

/// The full result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct McResult {
    /// Runs.
    pub runs: usize,
    /// Base seed.
    pub seed: u64,
    /// "roll" or "both".
    pub axes: String,
    /// Gyro bias, rad/s.
    pub gyro_bias: f64,
    /// Drag exponent of the simulation.
    pub drag_exponent: f64,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// The rate the estimator got, Hz, when the flight was logged at a
    /// lower rate than flown.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub log_rate_hz: Option<f64>,
    /// How it was decimated: "averaged" (anti-alias boxcar) or "plain".
    #[serde(skip_serializing_if = "Option::is_none")]
    pub decimation: Option<&'static str>,
    /// Tables per method name.
    pub methods: BTreeMap<String, MethodTables>,
    /// Window study: per method, per window length in s, per pair.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub windows: BTreeMap<String, BTreeMap<String, BTreeMap<String, Stats>>>,
    /// Drag-law study (when the exponent is not zero).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub drag_law: BTreeMap<String, DragLawStudy>,
    /// Wall time, s.
    pub elapsed_s: f64,
}

/// Ratio estimates of one dataset: per axis, per method (None = failed).
type DatasetEstimates = Vec<BTreeMap<Method, Option<RatioEstimate>>>;

/// All estimates of one run: per mass index, the full-length dataset and
/// per window length.
struct RunEstimates {
    full: Vec<DatasetEstimates>,
    windows: Vec<Vec<DatasetEstimates>>,
}

fn dataset_seed(seed: u64, run: usize, mass: usize) -> u64 {
    // splitmix64 of a unique index, so neighbouring runs are unrelated
    let mut z = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ ((run as u64) << 8 | mass as u64);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The whole number of flown samples per logged one (at least 1).
pub fn decimation_factor(rate_hz: f64, log_rate_hz: f64) -> usize {
    (rate_hz / log_rate_hz).round().max(1.0) as usize
}

fn one_run(cfg: &McConfig, run: usize) -> RunEstimates {
    let mut full = Vec::new();
    let mut windows = vec![Vec::new(); cfg.windows_s.len()];
    for (j, &m) in MASSES.iter().enumerate() {
        let mut s = Scenario::paper(m, dataset_seed(cfg.seed, run, j)).with_rate(cfg.rate_hz);
        s.pitch = cfg.both_axes;
        s.gyro_bias = cfg.gyro_bias;
        s.gamma = cfg.drag_exponent;
        let f = simulate(&s);
        let flown: Vec<_> = std::iter::once(&f.roll).chain(f.pitch.as_ref()).collect();
        let (axes, ts): (Vec<AxisSeries>, f64) = match cfg.log_rate {
            None => (flown.into_iter().cloned().collect(), s.ts),
            Some((hz, how)) => {
                let r = decimation_factor(cfg.rate_hz, hz);
                let axes = flown.iter().map(|a| decimate_axis(a, r, how)).collect();
                (axes, s.ts * r as f64)
            }
        };
        let n = axes[0].gyro.len();
        full.push(
            axes.iter()
                .map(|a| estimate_all(&a.view(), ts, &cfg.methods))
                .collect(),
        );
        for (w, &len_s) in cfg.windows_s.iter().enumerate() {
            let k = ((len_s / ts).round() as usize).min(n);
            let ms: Vec<Method> = cfg
                .methods
                .iter()
                .copied()
                .filter(|m| matches!(m, Method::Iv | Method::Ivb))
                .collect();
            windows[w].push(
                axes.iter()
                    .map(|a| estimate_all(&a.window(n - k, n), ts, &ms))
                    .collect(),
            );
        }
    }
    RunEstimates { full, windows }
}

/// Mass of dataset `cur` from reference dataset `reference` (same run),
/// per axis with its own drag law, fused over axes.
fn pair_mass(
    method: Method,
    reference: &DatasetEstimates,
    m_ref: f64,
    cur: &DatasetEstimates,
    gamma: f64,
) -> Option<MassEstimate> {
    let per_axis: Vec<MassEstimate> = reference
        .iter()
        .zip(cur)
        .filter_map(|(r, c)| {
            let (r, c) = ((*r.get(&method)?)?, (*c.get(&method)?)?);
            let law = DragLaw::from_one(
                ReferenceFlight {
                    mass: m_ref,
                    a: r.a,
                    var_a: r.var_a,
                },
                gamma,
            )
            .ok()?;
            law.mass(c.a, c.var_a).ok()
        })
        .collect();
    if per_axis.len() < reference.len() {
        return None;
    }
    fuse(&per_axis)
}

/// The ratio of one dataset fused over axes.
fn fused_ratio(method: Method, d: &DatasetEstimates) -> Option<f64> {
    let per: Vec<Gaussian> = d
        .iter()
        .filter_map(|axis| {
            let e = (*axis.get(&method)?)?;
            Some(Gaussian::new(e.a, e.var_a))
        })
        .collect();
    if per.len() < d.len() {
        return None;
    }
    fuse(&per).map(|f| f.mean)
}

fn gram_key(m: f64) -> String {
    format!("{}", (m * 1000.0).round() as i64)
}

/// Table V/VI for one method: `get(run, i, j)` gives the reference and the
/// current dataset of a run for masses `i` and `j`.
fn pair_tables<'a>(
    method: Method,
    n_runs: usize,
    get: impl Fn(usize, usize, usize) -> (&'a DatasetEstimates, &'a DatasetEstimates),
    gamma: f64,
) -> BTreeMap<String, Stats> {
    let mut out = BTreeMap::new();
    for (i, &mr) in MASSES.iter().enumerate() {
        for (j, &mc) in MASSES.iter().enumerate().filter(|(j, _)| *j != i) {
            let v: Vec<f64> = (0..n_runs)
                .filter_map(|r| {
                    let (reference, current) = get(r, i, j);
                    pair_mass(method, reference, mr, current, gamma).map(|m| m.mass)
                })
                .collect();
            out.insert(
                format!("{}->{}", gram_key(mr), gram_key(mc)),
                Stats::of(&v, mc),
            );
        }
    }
    out
}

/// Runs the Monte Carlo.
pub fn run(cfg: &McConfig) -> McResult {
    let start = std::time::Instant::now();
    let runs: Vec<RunEstimates> = (0..cfg.runs)
        .into_par_iter()
        .map(|r| one_run(cfg, r))
        .collect();
    let full: Vec<&Vec<DatasetEstimates>> = runs.iter().map(|r| &r.full).collect();
    let mut methods = BTreeMap::new();
    for &method in &cfg.methods {
        let mut lambda1 = BTreeMap::new();
        let mut failures = 0;
        for (j, &m) in MASSES.iter().enumerate() {
            let v: Vec<f64> = full
                .iter()
                .filter_map(|r| fused_ratio(method, &r[j]).map(|a| a * m))
                .collect();
            failures += cfg.runs - v.len();
            let truth = 0.36 * (m / 0.455f64).powf(cfg.drag_exponent);
            lambda1.insert(gram_key(m), Stats::of(&v, truth));
        }
        let mass = pair_tables(
            method,
            full.len(),
            |r, i, j| (&full[r][i], &full[r][j]),
            0.0,
        );
        methods.insert(
            method.name().to_string(),
            MethodTables {
                lambda1,
                mass,
                failures,
            },
        );
    }
    let mut windows = BTreeMap::new();
    for &method in cfg
        .methods
        .iter()
        .filter(|m| matches!(m, Method::Iv | Method::Ivb))
    {
        let mut per_window = BTreeMap::new();
        for (w, &len_s) in cfg.windows_s.iter().enumerate() {
            // reference: the full 55 s flight; current: its last `len_s` seconds
            let get = |r: usize, i: usize, j: usize| (&runs[r].full[i], &runs[r].windows[w][j]);
            let out = pair_tables(method, runs.len(), get, 0.0);
            per_window.insert(format!("{len_s}"), out);
        }
        if !per_window.is_empty() {
            windows.insert(method.name().to_string(), per_window);
        }
    }
    let mut drag_law = BTreeMap::new();
    if cfg.drag_exponent != 0.0 {
        for &method in cfg
            .methods
            .iter()
            .filter(|m| matches!(m, Method::Iv | Method::Ivb))
        {
            drag_law.insert(
                method.name().to_string(),
                drag_study(method, &full, cfg.drag_exponent),
            );
        }
    }
    McResult {
        runs: cfg.runs,
        seed: cfg.seed,
        axes: if cfg.both_axes { "both" } else { "roll" }.into(),
        gyro_bias: cfg.gyro_bias,
        drag_exponent: cfg.drag_exponent,
        rate_hz: cfg.rate_hz,
        log_rate_hz: cfg.log_rate.map(|(hz, _)| hz),
        decimation: cfg.log_rate.map(|(_, how)| match how {
            Decimation::Averaged => "averaged",
            Decimation::Plain => "plain",
        }),
        methods,
        windows,
        drag_law,
        elapsed_s: start.elapsed().as_secs_f64(),
    }
}

/// The 510 g flight from the 455 g and 582 g references: the paper law
/// from each, and the law whose exponent is fitted from both (roll axis).
fn drag_study(method: Method, runs: &[&Vec<DatasetEstimates>], gamma: f64) -> DragLawStudy {
    let mut fitted = Vec::new();
    let mut from_455 = Vec::new();
    let mut from_582 = Vec::new();
    let mut law_fit = Vec::new();
    for r in runs {
        let get = |j: usize| r[j][0].get(&method).copied().flatten();
        let (Some(e455), Some(e510), Some(e582)) = (get(0), get(1), get(2)) else {
            continue;
        };
        let flight = |m: f64, e: RatioEstimate| ReferenceFlight {
            mass: m,
            a: e.a,
            var_a: e.var_a,
        };
        if let Ok(l) = DragLaw::from_one(flight(0.455, e455), 0.0)
            && let Ok(m) = l.mass(e510.a, e510.var_a)
        {
            from_455.push(m.mass);
        }
        if let Ok(l) = DragLaw::from_one(flight(0.582, e582), 0.0)
            && let Ok(m) = l.mass(e510.a, e510.var_a)
        {
            from_582.push(m.mass);
        }
        if let Ok(l) = DragLaw::fit(&[flight(0.455, e455), flight(0.582, e582)]) {
            fitted.push(l.gamma);
            if let Ok(m) = l.mass(e510.a, e510.var_a) {
                law_fit.push(m.mass);
            }
        }
    }
    let mut mass_510 = BTreeMap::new();
    mass_510.insert("paper_law_from_455".into(), Stats::of(&from_455, 0.510));
    mass_510.insert("paper_law_from_582".into(), Stats::of(&from_582, 0.510));
    mass_510.insert("fitted_law_455_582".into(), Stats::of(&law_fit, 0.510));
    DragLawStudy {
        true_exponent: gamma,
        fitted_exponent: Stats::of(&fitted, gamma),
        mass_510,
    }
}

/// The worst (largest) mass RMSE over the six pairs of one method, kg.
pub fn worst_pair_rmse(t: &MethodTables) -> f64 {
    t.mass.values().map(|s| s.rmse).fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_of_known_values() {
        let s = Stats::of(&[1.0, 2.0, 3.0], 2.0);
        assert!((s.mean - 2.0).abs() < 1e-12 && (s.sd - 1.0).abs() < 1e-12);
        assert!((s.rmse - (2.0f64 / 3.0).sqrt()).abs() < 1e-12);
    }

    /// GIVEN a small Monte Carlo WHEN run THEN IV is accurate and LS is
    /// biased, as the paper found (tolerances from the 100-run spread).
    #[test]
    fn small_monte_carlo_reproduces_the_paper_ordering() {
        let cfg = McConfig {
            runs: 6,
            methods: vec![Method::Ls, Method::Iv, Method::Ivb],
            ..McConfig::default()
        };
        let r = run(&cfg);
        let iv = worst_pair_rmse(&r.methods["iv"]);
        let ls = worst_pair_rmse(&r.methods["ls"]);
        assert!(iv < 0.016, "IV worst-pair RMSE {iv}");
        assert!(ls > 3.0 * iv, "LS {ls} against IV {iv}");
        assert_eq!(r.methods["ivb"].failures, 0);
    }
}
