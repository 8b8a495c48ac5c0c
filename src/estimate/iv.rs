//! The closed-loop extended instrumental-variable method (paper eqs. 18-21)
//! and the project's bias-robust variant.
//!
//! Steps, each its own function below:
//!
//! 1. High-order models from the pilot's reference `delta` to the gyro and
//!    to the accelerometer, fitted by least squares on an orthonormal basis
//!    ([`crate::signal::obf`]); their outputs are the noise-free `p0`, `y0`
//!    (`delta` is external, so they carry none of the sensor noise).
//! 2. Instruments: the regressors built from `(p0, y0)` plus two extra lags
//!    (five instruments for three parameters).
//! 3. A first, unfiltered pass: the seed.
//! 4. A noise model of the first-pass residual and the prefilter `L` built
//!    from it. The equation error is about `A(q) e_acc - B(q) e_gyro`:
//!    double-differenced accelerometer noise. The shared spec ("What a
//!    faithful IV needs") measured that an unstructured AR/ARMA model of it
//!    fails (its inverse is a near double integrator longer than the
//!    data), and pins down what works: `H = A_r / D` with `A_r = A(q, a)`
//!    whose roots are clipped to radius 0.99 (here a time constant, so that
//!    any sample rate gets the same clip: 0.5 s is 0.99 at 200 Hz), `D` an
//!    AR(10) of the residual filtered by `1 / A_r`, `L = D / A_r` applied
//!    from zero state, the two impulse responses of `L` (the unknown
//!    initial condition of `1 / A_r`) as extra regressors that are their own
//!    instruments, and the first filtered samples dropped.
//! 5. A second pass on the filtered data, weighted with `Q = (Z'Z)^-1`; the
//!    covariance of eq. 21; then `a` and its variance by eq. 10/11.
//!
//! The literal recipe (unstructured AR prefilter of the residual) is kept
//! as [`Prefilter::LiteralAr`] so that its failure can be measured.
//!
//! The project's variant ([`IvOptions::bias_robust`]) adds a constant to the
//! model (and to the reference models): a gyro bias `b` adds `4 b beta1` to
//! the equation, which biases the paper's IV by a few percent; the constant
//! absorbs it (an accelerometer bias is already cancelled by the model's
//! integrator). It also repeats step 4-5 once more with the refined `a`.

use super::ratio::RatioEstimate;
use super::regression::{Columns, T0, ratio_from_fit};
use super::robust_iv::instrumental_variables_robust;
use crate::error::{EstimateError, Result};
use crate::model::LateralModel;
use crate::sample::AxisView;
use crate::signal::ar::fit_ar;
use crate::signal::filter::{Filter, poly_mul};
use crate::signal::obf::{basis_signals, poles_from_time_constants};
use crate::signal::solve::{LinearFit, instrumental_variables, least_squares_many};

/// The prefilter of the filtered passes.
#[derive(Debug, Clone, PartialEq)]
pub enum Prefilter {
    /// `L = D / A_r`: `A_r = A(q, a)` with its roots clipped to
    /// `exp(-Ts / clip_tau_s)`, `D` an AR model of the residual filtered by
    /// `1 / A_r` (order 0: `D = 1`).
    Structured {
        /// Clip time constant, s.
        clip_tau_s: f64,
        /// Order of the AR model `D`.
        ar_order: usize,
        /// Add the two initial-condition regressors.
        initial_conditions: bool,
    },
    /// The paper's recipe read literally: `L = D` with `D` an AR model of
    /// the first-pass residual.
    LiteralAr {
        /// Order of the AR model.
        order: usize,
    },
}

impl Prefilter {
    /// The clip time constant of the structured prefilter, s (the segment
    /// estimator's; the literal recipe has none and gets the paper's).
    pub fn clip_tau_s(&self) -> f64 {
        match self {
            Prefilter::Structured { clip_tau_s, .. } => *clip_tau_s,
            Prefilter::LiteralAr { .. } => PAPER_CLIP_TAU_S,
        }
    }
}

/// The structured prefilter's clip: 0.99 at 200 Hz, as the spec.
const PAPER_CLIP_TAU_S: f64 = 0.5;

/// Options of the IV estimator.
#[derive(Debug, Clone, PartialEq)]
pub struct IvOptions {
    /// Prefilter of the filtered passes.
    pub prefilter: Prefilter,
    /// Filtered passes (each rebuilds the prefilter from the latest estimate).
    pub passes: usize,
    /// Model a constant (sensor bias) in the equation and reference models.
    pub bias_term: bool,
    /// Order of the AR model of the final residual used for the covariance
    /// sandwich (0: the white-noise formula of eq. 21).
    pub covariance_ar_order: usize,
    /// Time constants of the orthonormal basis of the reference models, s.
    pub basis_time_constants_s: Vec<f64>,
}

impl IvOptions {
    /// The paper's closed-loop IV with the structured prefilter, as tuned
    /// on the paper scenario (docs/results.md): roots clipped at a 0.5 s
    /// time constant (0.99 at 200 Hz, as the spec), `D = 1` (an AR(10) `D`
    /// doubled the error here), initial-condition terms.
    pub fn paper() -> Self {
        Self {
            prefilter: Prefilter::Structured {
                clip_tau_s: PAPER_CLIP_TAU_S,
                ar_order: 0,
                initial_conditions: true,
            },
            passes: 2,
            bias_term: false,
            covariance_ar_order: 10,
            basis_time_constants_s: default_basis(),
        }
    }

    /// The recipe read literally: an AR(20) prefilter of the residual.
    pub fn literal() -> Self {
        Self {
            prefilter: Prefilter::LiteralAr { order: 20 },
            ..Self::paper()
        }
    }

    /// The project's bias-robust IV: the paper's plus a constant term.
    pub fn bias_robust() -> Self {
        Self {
            bias_term: true,
            ..Self::paper()
        }
    }
}

/// Time constants spanning a multicopter's closed-loop dynamics, 8 ms to 4 s.
pub fn default_basis() -> Vec<f64> {
    let base = [4.0, 2.0, 1.0, 0.5, 0.25, 0.12, 0.06, 0.03, 0.015, 0.008];
    base.iter().chain(base[..6].iter()).copied().collect()
}

/// The IV estimate of `a` from one axis.
pub fn estimate(data: &AxisView<'_>, ts: f64, opts: &IvOptions) -> Result<RatioEstimate> {
    data.validate(64)?;
    if !(ts.is_finite() && ts > 0.0) {
        return Err(EstimateError::InvalidArgument(format!("sample time {ts}")));
    }
    let (p0, y0) = noise_free_outputs(data, ts, opts)?;
    estimate_with_instruments(data, ts, opts, &p0, &y0)
}

/// Steps 2-5 with given noise-free outputs `p0`, `y0` (from step 1, or
/// exact ones in tests).
pub fn estimate_with_instruments(
    data: &AxisView<'_>,
    ts: f64,
    opts: &IvOptions,
    p0: &[f64],
    y0: &[f64],
) -> Result<RatioEstimate> {
    let model = LateralModel::new(ts);
    let measured = Columns::new(data.gyro, data.accel)?;
    let instruments = Columns::new(p0, y0)?;
    let ones = vec![1.0; measured.len()];
    let constant = opts.bias_term.then_some(&ones[..]);
    let n_psi = 3;
    let to_ratio = |f: &LinearFit| ratio_from_fit(&model, f);
    let cov_order = opts.covariance_ar_order;

    // The literal recipe starts from an unfiltered pass.
    let mut current: Option<(f64, Vec<f64>)> = None;
    if matches!(opts.prefilter, Prefilter::LiteralAr { .. }) {
        let fit = pass(&measured, &instruments, constant, &[], 0, cov_order)?;
        let (ratio, _) = to_ratio(&fit)?;
        let c = opts.bias_term.then(|| fit.coef[n_psi]);
        current = Some((ratio.a, residual(&measured, &model, ratio.a, c)));
    }

    // Filtered passes, none once the prefilter no longer changes (at 200 Hz
    // the clip binds, so one pass is final unless `D` is estimated).
    let mut last = None;
    for _ in 0..opts.passes.max(1) {
        let (filter, ic) = prefilter(&opts.prefilter, &model, ts, current.as_ref())?;
        let drop = filter.numerator().len() + filter.denominator().len();
        let fm = measured.map(|c| filter.apply(c));
        let fi = instruments.map(|c| filter.apply(c));
        let fones = opts.bias_term.then(|| filter.apply(&ones));
        let ics: Vec<Vec<f64>> = if ic {
            (0..2).map(|d| filter.impulse(fm.len(), d)).collect()
        } else {
            Vec::new()
        };
        let f = pass(&fm, &fi, fones.as_deref(), &ics, drop, cov_order)?;
        let (ratio, est) = to_ratio(&f)?;
        let c = opts.bias_term.then(|| f.coef[n_psi]);
        current = Some((ratio.a, residual(&measured, &model, ratio.a, c)));
        last = Some(est);
        if prefilter(&opts.prefilter, &model, ts, current.as_ref())?.0 == filter {
            break;
        }
    }
    let est = last.ok_or(EstimateError::InvalidArgument("no IV pass ran".into()))?;
    Ok(RatioEstimate {
        samples: data.len(),
        ..est
    })
}

/// Step 4: the prefilter from the latest `(a, residual)`, and whether the
/// initial-condition regressors go with it.
fn prefilter(
    kind: &Prefilter,
    model: &LateralModel,
    ts: f64,
    current: Option<&(f64, Vec<f64>)>,
) -> Result<(Filter, bool)> {
    Ok(match kind {
        Prefilter::Structured {
            clip_tau_s,
            ar_order,
            initial_conditions,
        } => {
            let clip = (-ts / clip_tau_s).exp();
            let a_r = clipped_denominator(model, current.map(|c| c.0), clip);
            let d = match current {
                Some((_, res)) if *ar_order > 0 => {
                    fit_ar(&Filter::all_pole(&a_r).apply(res), *ar_order)?.0
                }
                _ => vec![1.0],
            };
            (Filter::new(&d, &a_r), *initial_conditions)
        }
        Prefilter::LiteralAr { order } => {
            let res = current.ok_or(EstimateError::InvalidArgument(
                "literal prefilter needs a seed".into(),
            ))?;
            (Filter::fir(&fit_ar(&res.1, *order)?.0), false)
        }
    })
}

/// Step 1: `p0`, `y0` from least-squares models on the reference.
pub fn noise_free_outputs(
    data: &AxisView<'_>,
    ts: f64,
    opts: &IvOptions,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let poles = poles_from_time_constants(&opts.basis_time_constants_s, ts)?;
    let basis = basis_signals(data.reference, &poles);
    let ones = vec![1.0; data.len()];
    let mut cols: Vec<&[f64]> = basis.iter().map(|b| b.as_slice()).collect();
    if opts.bias_term {
        cols.push(&ones);
    }
    let fits = least_squares_many(&cols, &[data.gyro, data.accel]).map_err(|e| match e {
        EstimateError::Singular(_) => {
            EstimateError::NoExcitation("the reference does not move".into())
        }
        other => other,
    })?;
    let (fit_p, fit_y) = (&fits[0], &fits[1]);
    Ok((fit_p.fitted(&cols), fit_y.fitted(&cols)))
}

/// `A(q, a)` with both roots (1 and `(4 - 2 a Ts) / (4 + 2 a Ts)`) clipped
/// to `clip`; without an estimate of `a` yet, both roots at the clip.
pub fn clipped_denominator(model: &LateralModel, a: Option<f64>, clip: f64) -> Vec<f64> {
    let rho = a.map_or(1.0, |a| model.theta(a)[1]);
    let r1 = clip.min(1.0);
    let r2 = rho.clamp(-clip, clip);
    poly_mul(&[1.0, -r1], &[1.0, -r2])
}

/// One extended IV pass on (possibly filtered) columns, skipping `drop` rows.
fn pass(
    m: &Columns,
    z: &Columns,
    constant: Option<&[f64]>,
    ics: &[Vec<f64>],
    drop: usize,
    cov_ar_order: usize,
) -> Result<LinearFit> {
    let n = m.len();
    if n <= drop + 16 {
        return Err(EstimateError::TooShort {
            needed: drop + 17 + T0,
            got: n + T0,
        });
    }
    fn s(c: &[f64], drop: usize) -> &[f64] {
        &c[drop..]
    }
    let mut x: Vec<&[f64]> = m.regressors().iter().map(|c| s(c, drop)).collect();
    let mut w: Vec<&[f64]> = z.instruments().iter().map(|c| s(c, drop)).collect();
    for extra in constant.into_iter().chain(ics.iter().map(|v| v.as_slice())) {
        x.push(s(extra, drop));
        w.push(s(extra, drop));
    }
    let solve = |target: &[f64]| {
        if cov_ar_order > 0 {
            instrumental_variables_robust(&w, &x, target, cov_ar_order)
        } else {
            instrumental_variables(&w, &x, target)
        }
    };
    solve(s(&m.target, drop))
}

/// Equation error of the unfiltered data at the projected `psi(a)` (and the
/// fitted constant, filtered back by nothing: the constant's coefficient is
/// the same before and after an LTI prefilter).
fn residual(m: &Columns, model: &LateralModel, a: f64, constant: Option<f64>) -> Vec<f64> {
    let psi = model.psi(a);
    let c = constant.unwrap_or(0.0);
    (0..m.len())
        .map(|t| m.target[t] - psi[0] * m.level[t] - psi[1] * m.slope[t] - psi[2] * m.input[t] - c)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{Scenario, simulate};

    fn rel_errors(opts: &IvOptions, seeds: std::ops::Range<u64>, bias: f64) -> Vec<f64> {
        seeds
            .map(|seed| {
                let mut s = Scenario::paper(0.510, seed);
                s.gyro_bias = bias;
                let f = simulate(&s);
                let e = estimate(&f.roll.view(), s.ts, opts).unwrap();
                e.a / s.ratio_for(0.510) - 1.0
            })
            .collect()
    }

    /// GIVEN the reference models WHEN fitted on a noise-free closed loop
    /// THEN they reproduce the gyro and accelerometer.
    #[test]
    fn reference_models_recover_the_noise_free_closed_loop() {
        let mut s = Scenario::paper(0.455, 5);
        s.noise_sd = 0.0;
        s.w_v_sd = 0.0;
        let f = simulate(&s);
        let (p0, y0) = noise_free_outputs(&f.roll.view(), s.ts, &IvOptions::paper()).unwrap();
        let rel = |x: &[f64], y: &[f64]| {
            let e: f64 = x.iter().zip(y).map(|(a, b)| (a - b).powi(2)).sum();
            (e / y.iter().map(|v| v * v).sum::<f64>()).sqrt()
        };
        assert!(
            rel(&p0, &f.roll.gyro) < 0.03,
            "gyro fit {}",
            rel(&p0, &f.roll.gyro)
        );
        assert!(
            rel(&y0, &f.roll.accel) < 0.02,
            "accel fit {}",
            rel(&y0, &f.roll.accel)
        );
    }

    #[test]
    fn paper_iv_is_accurate_on_the_paper_scenario() {
        let e = rel_errors(&IvOptions::paper(), 0..8, 0.0);
        let rms = (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt();
        assert!(rms < 0.025, "relative RMSE {rms}: {e:?}");
    }

    #[test]
    fn reported_variance_matches_the_spread() {
        let s = Scenario::paper(0.455, 11);
        let f = simulate(&s);
        let e = estimate(&f.roll.view(), s.ts, &IvOptions::paper()).unwrap();
        // the Cramer-Rao limit is about 1.05 %; the stated sd must be near it
        assert!(
            e.rel_sd() > 0.006 && e.rel_sd() < 0.02,
            "rel sd {}",
            e.rel_sd()
        );
    }

    #[test]
    fn bias_robust_iv_handles_a_gyro_bias() {
        let e = rel_errors(&IvOptions::bias_robust(), 0..6, 0.01);
        let mean = e.iter().sum::<f64>() / e.len() as f64;
        assert!(mean.abs() < 0.01, "relative bias {mean}: {e:?}");
    }

    #[test]
    fn flat_reference_is_an_error_not_a_panic() {
        let n = 2000;
        let data = AxisView {
            gyro: &vec![0.01; n],
            accel: &vec![0.02; n],
            reference: &vec![0.0; n],
        };
        assert!(estimate(&data, 0.005, &IvOptions::paper()).is_err());
    }
}
