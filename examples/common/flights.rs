//! Simulated flights through the full pipeline, for the examples that
//! measure the estimator's statistics (`sd_check`, `null_rate`): the
//! vehicle kinds, a calibration per kind, one flight's final estimates
//! and its alerts. The settings are the embedded defaults with
//! docs/segments.sh's two overrides (limit 0.55 kg, payload step 0.04 kg).

use massest::calibrate::{CalibrateConfig, Capture, from_ratios};
use massest::detect::Severity;
use massest::drag_law::{DragLaw, MassEstimate};
use massest::estimate::fuse::Gaussian;
use massest::pipeline::{Output, Pipeline, PipelineConfig};
use massest::sample::{AxisSample, AxisSeries};
use massest::settings;
use massest::sim::{Flight, Mismatch, Scenario, simulate};

/// The overweight limit of docs/segments.sh, kg (above every unchanged
/// flight's true mass here).
pub const MAX_MASS_KG: f64 = 0.55;

/// A kind of vehicle and flight.
#[derive(Debug, Clone, Copy)]
pub struct Kind {
    /// Name in the tables.
    pub name: &'static str,
    /// True mass, kg.
    pub mass: f64,
    /// Flight time, s.
    pub seconds: f64,
    /// Both axes (roll and pitch), or roll only.
    pub pitch: bool,
    /// The mismatch test vehicle (drag exponent 0.5, its law fitted on
    /// flights at 0.455 and 0.582 kg) instead of the paper scenario.
    pub mismatch: bool,
}

impl Kind {
    /// A kind by its fields, in their order.
    pub const fn new(
        name: &'static str,
        mass: f64,
        seconds: f64,
        pitch: bool,
        mismatch: bool,
    ) -> Self {
        Self {
            name,
            mass,
            seconds,
            pitch,
            mismatch,
        }
    }

    /// The scenario of flight `seed`.
    pub fn scenario(&self, mass: f64, seconds: f64, seed: u64) -> Scenario {
        let mut s = Scenario::paper(mass, seed).with_duration(seconds);
        s.pitch = self.pitch;
        if self.mismatch {
            s.mismatch = Mismatch::test_vehicle();
            s.gamma = 0.5;
        }
        s
    }

    /// The true ratio, 1/s.
    pub fn true_ratio(&self) -> f64 {
        self.scenario(self.mass, 1.0, 0).ratio_for(self.mass)
    }

    /// The exact drag law per axis (no calibration error): the mass error
    /// is then the ratio's alone.
    pub fn exact_laws(&self) -> Vec<DragLaw> {
        let s = self.scenario(self.mass, 1.0, 0);
        let law = DragLaw {
            m_ref: self.mass,
            lambda_ref: s.ratio_for(self.mass) * self.mass,
            gamma: s.gamma,
            cov: [[0.0; 2]; 2],
        };
        vec![law; if self.pitch { 2 } else { 1 }]
    }

    /// A calibration as a pilot would make it: three 90 s flights at
    /// 0.455 kg (paper scenario, gamma 0), or 90 s flights at 0.455 and
    /// 0.582 kg with gamma fitted (mismatch), as docs/segments.sh does.
    /// Every flight has its own seed: two flights on one seed share their
    /// gusts and noise, so their ratio errors are alike and the fitted law
    /// is off by about as much at every mass, while the fit treats them as
    /// independent and states a third less.
    pub fn calibrated_laws(&self, seed: u64) -> Vec<DragLaw> {
        let cfg = settings::calibrate(&settings::defaults(), None);
        let flights: Vec<(f64, u64)> = if self.mismatch {
            vec![(0.455, seed), (0.582, seed + 1)]
        } else {
            (1..=3).map(|k| (0.455, seed + k)).collect()
        };
        let cfg = CalibrateConfig {
            drag_exponent: (!self.mismatch).then_some(0.0),
            ..cfg
        };
        let ratios = flights
            .iter()
            .map(|(m, sd)| {
                let mut c = Capture::new(*m);
                for s in simulate(&self.scenario(*m, 90.0, *sd)).samples() {
                    c.push(&s);
                }
                c.ratios("cal", &cfg).expect("a calibration flight")
            })
            .collect();
        from_ratios(ratios, &cfg, 0).expect("a calibration").laws()
    }
}

/// The kinds of `null_rate` (and `land_trace`, which traces one of them):
/// the paper scenario at 0.455 kg and the mismatch vehicle at 0.510 kg,
/// roll only and both axes, 90 s and 10-minute flights.
pub const NULL_KINDS: [Kind; 8] = [
    Kind::new("paper roll 90 s", 0.455, 90.0, false, false),
    Kind::new("paper roll 600 s", 0.455, 600.0, false, false),
    Kind::new("paper both 90 s", 0.455, 90.0, true, false),
    Kind::new("paper both 600 s", 0.455, 600.0, true, false),
    Kind::new("mismatch roll 90 s", 0.510, 90.0, false, true),
    Kind::new("mismatch roll 600 s", 0.510, 600.0, false, true),
    Kind::new("mismatch both 90 s", 0.510, 90.0, true, true),
    Kind::new("mismatch both 600 s", 0.510, 600.0, true, true),
];

/// The pipeline settings of the measurements.
pub fn config() -> PipelineConfig {
    let mut c = settings::pipeline(&settings::defaults());
    c.detector.payload_step_kg = 0.04;
    c.detector.max_mass_kg = MAX_MASS_KG;
    c
}

/// What one flight gave.
#[derive(Debug, Clone)]
pub struct FlightResult {
    /// The last output's ratio and its variance per axis, 1/s.
    pub ratio: Vec<Option<Gaussian>>,
    /// The last output's fused mass.
    pub mass: Option<MassEstimate>,
    /// Payload warnings raised.
    pub warnings: usize,
    /// LAND NOW alerts raised (repeats included).
    pub land: usize,
    /// Changes decided.
    pub changes: usize,
    /// Largest scan statistic of a decided change (0 when none).
    pub worst_stat: f64,
    /// Each decided change: when it was decided, where it was placed, its
    /// and its statistic.
    pub decided: Vec<[f64; 3]>,
}

/// Flies `f` through a fresh pipeline with `laws`.
pub fn fly(f: &Flight, laws: &[DragLaw]) -> FlightResult {
    let axes = if f.pitch.is_some() { 2 } else { 1 };
    let mut pipe = Pipeline::new(config(), f.ts, axes, Some(laws.to_vec())).expect("a pipeline");
    let sample = |a: &AxisSeries, k: usize| AxisSample {
        gyro: a.gyro[k],
        accel: a.accel[k],
        reference: a.reference[k],
    };
    let mut last: Option<Output> = None;
    let (mut warnings, mut land) = (0, 0);
    for k in 0..f.roll.len() {
        let mut s = vec![sample(&f.roll, k)];
        s.extend(f.pitch.as_ref().map(|p| sample(p, k)));
        if let Some(o) = pipe.push(k as f64 * f.ts, &s) {
            warnings += o
                .alerts
                .iter()
                .filter(|a| a.severity == Severity::Warning)
                .count();
            land += o
                .alerts
                .iter()
                .filter(|a| a.severity == Severity::Critical)
                .count();
            last = Some(o);
        }
    }
    let changes = pipe.changes();
    FlightResult {
        ratio: last.as_ref().map(|o| o.ratio.clone()).unwrap_or_default(),
        mass: last.and_then(|o| o.mass),
        warnings,
        land,
        changes: changes.len(),
        worst_stat: changes.iter().map(|c| c.stat).fold(0.0, f64::max),
        decided: changes
            .iter()
            .map(|c| [c.detected_t_s, c.t_s, c.stat])
            .collect(),
    }
}
