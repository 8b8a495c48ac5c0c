//! Calibration from flights of known mass: the capture of a flight's
//! gated samples and the fit of the drag laws. Below the estimator driver,
//! which captures the daemon's calibration flights with it; reading logs
//! to calibrate from is [`crate::calibrate_logs`], beside replay.
//!
//! Every in-flight segment long enough is estimated with the pipeline's
//! IV, per axis, and the segments are fused by their variances. One mass
//! gives `lambda` per axis at the configured exponent; two or more
//! different masses also fit the exponent (unless it is given).
//!
//! Where the samples carry the motors' outputs, the capture also runs the
//! thrust channel's tracker over the flight ([`Capture::with_thrust`]):
//! each flight's thrust calibration, and the flights' together with their
//! between-flight variance
//! ([`crate::estimate::thrust::ThrustCalibration::combine`]), are saved
//! beside the drag laws.

use crate::calibration::{AXES, AxisCalibration, Calibration, FORMAT, Source, VERSION};
use crate::drag_law::{DragLaw, ReferenceFlight};
use crate::estimate::fuse::{Gaussian, fuse};
use crate::estimate::iv::{self, IvOptions};
use crate::estimate::segments;
use crate::estimate::thrust::{ThrustCalibration, ThrustConfig, ThrustTracker};
use crate::ingest::ReaderConfig;
use crate::sample::{AxisSeries, AxisView, FlightSample};
use std::collections::BTreeMap;
use thiserror::Error;

/// Fitting the drag exponent needs masses this far apart (heaviest over
/// lightest): with a ratio known to about 1 %, 10 % apart gives the
/// exponent to about 0.15.
const MIN_MASS_SPREAD: f64 = 1.1;

/// Why a calibration could not be made.
#[derive(Debug, Error)]
pub enum CalibrateError {
    /// A log could not be read.
    #[error("{file}: {source}")]
    Io {
        /// The log.
        file: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A flight gave no usable estimate.
    #[error("{file}: {reason}")]
    Unusable {
        /// The log.
        file: String,
        /// Why.
        reason: String,
    },
    /// The laws could not be fitted.
    #[error("drag law: {0}")]
    Fit(String),
}

/// Calibration settings.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrateConfig {
    /// Logs to samples.
    pub reader: ReaderConfig,
    /// The estimator.
    pub iv: IvOptions,
    /// Shortest segment used, s.
    pub min_segment_s: f64,
    /// Fixed drag exponent; None fits it from different masses (else 0).
    pub drag_exponent: Option<f64>,
    /// Exponent where it is not fitted and not given.
    pub default_drag_exponent: f64,
    /// An axis whose ratio is less certain than this (relative sd) is left out.
    pub max_rel_sd: f64,
}

/// A calibration flight being captured: its in-flight segments per axis
/// (roll, pitch) at the measured period. The one capture of the daemon's
/// calibration flights and of `massest calibrate` (both through
/// [`crate::driver::Driver`]).
#[derive(Debug, Clone)]
pub struct Capture {
    mass_kg: f64,
    segments: Vec<[AxisSeries; 2]>,
    period_s: Option<f64>,
    samples: u64,
    /// The thrust channel's tracker over the flight, where asked for.
    thrust: Option<ThrustTracker>,
}

impl Capture {
    /// An empty capture of a flight at `mass_kg`.
    pub fn new(mass_kg: f64) -> Self {
        Self {
            mass_kg,
            segments: Vec::new(),
            period_s: None,
            samples: 0,
            thrust: None,
        }
    }

    /// The same capture running the thrust channel's tracker with the
    /// settings `cfg` over the flight's samples that carry the vertical
    /// channel (settings it refuses capture no thrust calibration).
    pub fn with_thrust(mut self, cfg: ThrustConfig) -> Self {
        self.thrust = ThrustTracker::new(cfg).ok();
        self
    }

    /// The flight's thrust calibration at its known mass, where the
    /// tracker learned a block.
    pub fn thrust_calibration(&self) -> Option<ThrustCalibration> {
        self.thrust.as_ref()?.calibration(self.mass_kg).ok()
    }

    /// The known mass, kg.
    pub fn mass_kg(&self) -> f64 {
        self.mass_kg
    }

    /// Samples captured.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Adds one gated flight sample (a new segment where the data broke).
    pub fn push(&mut self, s: &FlightSample) {
        if s.new_segment || self.segments.is_empty() {
            self.segments.push(Default::default());
        }
        if let Some(seg) = self.segments.last_mut() {
            for (series, a) in seg.iter_mut().zip(s.axes) {
                series.push(a);
            }
        }
        self.period_s = Some(s.period_s);
        self.samples += 1;
        if let Some(t) = self.thrust.as_mut() {
            t.push(s);
        }
    }

    /// The flight's ratio per axis: every segment of at least
    /// `min_segment_s` estimated with the IV, fused by the variances. A
    /// segment whose ratio is at its floor ([`crate::model::RATIO_FLOOR`])
    /// is no estimate and left out; one less certain than `max_rel_sd` is
    /// left out where the axis has a more certain one (else the axis is
    /// what its segments give, its sd saying how little). An axis the
    /// flight gives nothing on has none; the flight is refused only when
    /// neither axis has an estimate.
    pub fn ratios(
        &self,
        label: &str,
        cfg: &CalibrateConfig,
    ) -> Result<FlightRatios, CalibrateError> {
        let unusable = |reason: String| CalibrateError::Unusable {
            file: label.into(),
            reason,
        };
        let Some(period) = self.period_s else {
            return Err(unusable("no armed flight with a pilot reference".into()));
        };
        let min_len = (cfg.min_segment_s / period).ceil() as usize;
        let mut per_axis = [None, None];
        for (axis, slot) in per_axis.iter_mut().enumerate() {
            let estimates: Vec<_> = self
                .segments
                .iter()
                .filter(|seg| seg[axis].len() >= min_len)
                .filter_map(|seg| segment_ratio(&seg[axis].view(), period, &cfg.iv))
                .filter(|e| crate::model::is_ratio_estimate(e.mean))
                .collect();
            let certain = estimates
                .iter()
                .any(|e| e.sd() <= cfg.max_rel_sd * e.mean.abs());
            let kept: Vec<Gaussian> = estimates
                .iter()
                .filter(|e| !certain || e.sd() <= cfg.max_rel_sd * e.mean.abs())
                .copied()
                .collect();
            *slot = fuse(&kept);
        }
        if per_axis.iter().all(Option::is_none) {
            return Err(unusable(format!(
                "no estimate on either axis: no in-flight segment of {:.0} s whose roll or pitch moved enough to show the drag (every ratio at its floor)",
                cfg.min_segment_s
            )));
        }
        Ok(FlightRatios {
            file: label.into(),
            mass: self.mass_kg,
            per_axis,
            samples: self.samples,
            rate_hz: 1.0 / period,
            thrust: self.thrust_calibration(),
        })
    }
}

/// One calibration segment's ratio: the batch IV's value with the larger
/// of its variance and the segment estimator's stated one over the same
/// samples ([`segments::estimate_view`]: the largest of the block
/// sandwich, the blocks' empirical variance with their neighbours'
/// correlation, and the scaled white-noise one).
///
/// ```text
/// a = a_IV,   var a = max(var_IV, var_seg)
/// ```
///
/// The batch IV's variance (an AR sandwich of the residual) holds where
/// the model does; on a vehicle with physics it does not model (drag
/// that varies with thrust, gusts: `simulate --mismatch`) the error
/// wanders slowly and only the blocks' scatter sees it. With the batch
/// IV's variance alone the mismatch vehicle's calibrations stated a mass
/// sd a third to a half of their error, and LAND NOW fired on unchanged
/// flights 0.04 kg under the limit (docs/results.md, null rate). The
/// pipeline's segments state the same largest variance, so a calibration
/// is now as certain as a flight of the same length, not more.
fn segment_ratio(view: &AxisView<'_>, period: f64, opts: &IvOptions) -> Option<Gaussian> {
    let batch = iv::estimate(view, period, opts).ok()?;
    let var = match segments::estimate_view(view, period) {
        Ok(seg) if seg.var_a.is_finite() => batch.var_a.max(seg.var_a),
        _ => batch.var_a,
    };
    Some(Gaussian::new(batch.a, var))
}

/// One flight's ratio per axis, from [`Capture::ratios`].
#[derive(Debug, Clone, PartialEq)]
pub struct FlightRatios {
    file: String,
    mass: f64,
    per_axis: [Option<Gaussian>; 2],
    samples: u64,
    rate_hz: f64,
    thrust: Option<ThrustCalibration>,
}

/// A calibration from one flight's gated samples at a known mass (a
/// simulated flight, or samples a caller gated itself): the same capture
/// and fit as a calibration flight.
pub fn calibrate_samples(
    label: &str,
    mass_kg: f64,
    samples: impl IntoIterator<Item = FlightSample>,
    cfg: &CalibrateConfig,
    now_unix_s: u64,
) -> Result<Calibration, CalibrateError> {
    let mut c = Capture::new(mass_kg);
    for s in samples {
        c.push(&s);
    }
    from_ratios(vec![c.ratios(label, cfg)?], cfg, now_unix_s)
}

/// The laws from the flights' ratios (one or more flights).
pub fn from_ratios(
    ratios: Vec<FlightRatios>,
    cfg: &CalibrateConfig,
    now_unix_s: u64,
) -> Result<Calibration, CalibrateError> {
    if ratios.is_empty() {
        return Err(CalibrateError::Fit("no flight to calibrate from".into()));
    }
    let distinct = {
        let mut m: Vec<f64> = ratios.iter().map(|r| r.mass).collect();
        m.sort_by(f64::total_cmp);
        m.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
        m.len()
    };
    let fit_gamma = cfg.drag_exponent.is_none() && distinct >= 2;
    if fit_gamma {
        let (lo, hi) = ratios.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), r| {
            (lo.min(r.mass), hi.max(r.mass))
        });
        if hi / lo < MIN_MASS_SPREAD {
            return Err(CalibrateError::Fit(format!(
                "the masses {lo:.3} and {hi:.3} kg are too close to fit the drag exponent: the heaviest must be at least {:.0} % above the lightest (e.g. {lo:.3} and {:.3} kg); or give --drag-exponent G (0 is the paper's law) to calibrate on these flights",
                100.0 * (MIN_MASS_SPREAD - 1.0),
                lo * MIN_MASS_SPREAD
            )));
        }
    }
    let mut axes = BTreeMap::new();
    for (i, name) in AXES.iter().enumerate() {
        let flights: Vec<ReferenceFlight> = ratios
            .iter()
            .filter_map(|r| {
                r.per_axis[i].map(|e| ReferenceFlight {
                    mass: r.mass,
                    a: e.mean,
                    var_a: e.var,
                })
            })
            .collect();
        // an axis is calibrated only where every flight flew it
        if flights.len() < ratios.len() {
            continue;
        }
        let law = match cfg.drag_exponent {
            Some(g) => DragLaw::fit_with_gamma(&flights, g),
            None if distinct >= 2 => DragLaw::fit(&flights),
            None => DragLaw::fit_with_gamma(&flights, cfg.default_drag_exponent),
        }
        .map_err(|e| {
            CalibrateError::Fit(if fit_gamma {
                format!("{name} axis: {e}; the flights do not pin the drag exponent down: give --drag-exponent G (0 is the paper's law)")
            } else {
                format!("{name} axis: {e}")
            })
        })?;
        axes.insert(
            name.to_string(),
            AxisCalibration {
                lambda_ns_m: law.lambda_ref,
                lambda_sd: law.lambda_ref * law.cov[0][0].sqrt(),
                law,
            },
        );
    }
    let Some(first) = axes.values().next() else {
        return Err(CalibrateError::Fit(
            "no axis that every flight estimates: calibrate on flights that share an axis".into(),
        ));
    };
    let first_gamma = first.law.gamma;
    let fitted = cfg.drag_exponent.is_none() && distinct >= 2;
    let gammas: Vec<Gaussian> = axes
        .values()
        .map(|a| Gaussian::new(a.law.gamma, a.law.cov[1][1]))
        .collect();
    let (gamma, gamma_sd) = match fuse(&gammas) {
        Some(g) if fitted => (g.mean, g.sd()),
        _ => (first_gamma, 0.0),
    };
    let mut rates: Vec<f64> = ratios.iter().map(|r| r.rate_hz).collect();
    rates.sort_by(f64::total_cmp);
    Ok(Calibration {
        format: FORMAT.into(),
        version: VERSION,
        created_unix_s: now_unix_s,
        sources: ratios
            .iter()
            .map(|r| Source {
                file: r.file.clone(),
                mass_kg: r.mass,
                ratio: r
                    .per_axis
                    .iter()
                    .zip(AXES)
                    .filter_map(|(e, n)| e.map(|e| (n.to_string(), [e.mean, e.sd()])))
                    .collect(),
                samples: r.samples,
            })
            .collect(),
        reference_mass_kg: ratios[0].mass,
        sample_rate_hz: rates[rates.len() / 2],
        gamma,
        gamma_sd,
        gamma_fitted: fitted,
        axes,
        thrust: {
            let t: Vec<ThrustCalibration> = ratios.iter().filter_map(|r| r.thrust).collect();
            ThrustCalibration::combine(&t)
        },
    })
}
