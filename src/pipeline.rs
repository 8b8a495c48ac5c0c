//! The one estimation path the demo, replay and the daemon drive: samples
//! in, estimates and alerts out.
//!
//! Per sample, each axis's EKF is updated inline and the sample goes into
//! the segment estimator's open block ([`crate::estimate::segments`]).
//! Every closed block (`solve_every_s`):
//!
//! 1. the IV over the current segment (all usable data since take-off or
//!    since the last change, capped at `max_segment_s`) gives the ratio per
//!    axis; the calibrated drag law of each axis makes it a mass, fused
//!    over axes by the variances;
//! 2. the change scan looks for a change time in the last `window_s`; one
//!    whose statistic exceeds the threshold of the configured false-alarm
//!    rate and whose size is at least `payload_step_kg` splits the segment
//!    there and is reported with the change and its sd;
//! 3. a new flight's first segment is compared with the last flight's, so
//!    that a payload picked up on the ground is reported at take-off;
//! 4. the detector decides LAND NOW on the segment's mass.
//!
//! The clock is the samples' own time, so a replay decides exactly as the
//! daemon.

use crate::detect::{Alert, Detector, DetectorConfig, PayloadChange};
use crate::drag_law::{DragLaw, MassEstimate};
use crate::error::{EstimateError, Result};
use crate::estimate::Method;
use crate::estimate::change::Parts;
use crate::estimate::ekf::{Ekf, EkfConfig};
use crate::estimate::fuse::fuse;
use crate::estimate::iv::IvOptions;
use crate::estimate::segment_solve::RunRatio;
use crate::estimate::segments::{SegmentConfig, SegmentTracker};
pub use crate::sample::AxisSample;
use std::collections::BTreeMap;

/// A segment whose best change candidate stays below this statistic
/// (three sd) counts as free of changes.
const CLEAN_STAT: f64 = 9.0;

/// Pipeline settings.
#[derive(Debug, Clone, PartialEq)]
pub struct PipelineConfig {
    /// How far back the change scan looks for a change time, s.
    pub window_s: f64,
    /// Shortest first segment of a flight that is published, s.
    pub min_window_s: f64,
    /// Block length and decision period, s.
    pub solve_every_s: f64,
    /// Longest stretch of data one estimate uses, s.
    pub max_segment_s: f64,
    /// Correlation time between blocks allowed for in the stated sd, s.
    pub hac_s: f64,
    /// Payload warnings per flight hour allowed on an unchanged vehicle.
    pub false_alarms_per_hour: f64,
    /// Smallest relative change of the ratio that splits a segment when
    /// no drag law gives masses.
    pub min_relative_change: f64,
    /// IV options (basis and prefilter clip of the segment IV).
    pub iv: IvOptions,
    /// Per-sample random walk variance of the EKF's ratio (tracking; the
    /// paper's 1.25e-10 would take minutes to follow a payload).
    pub ekf_q_a: f64,
    /// Decisions.
    pub detector: DetectorConfig,
}

impl PipelineConfig {
    /// The segment estimator's settings at sample time `ts`.
    pub fn segments(&self, ts: f64) -> SegmentConfig {
        SegmentConfig {
            ts,
            block_s: self.solve_every_s,
            window_s: self.window_s,
            min_segment_s: self.min_window_s,
            max_segment_s: self.max_segment_s,
            hac_s: self.hac_s,
            false_alarms_per_hour: self.false_alarms_per_hour,
            basis_time_constants_s: self.iv.basis_time_constants_s.clone(),
            clip_tau_s: self.iv.prefilter.clip_tau_s(),
        }
    }
}

/// A change the segment estimator decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Change {
    /// Estimated time of the change, s (a take-off for a change between flights).
    pub t_s: f64,
    /// When it was decided, s.
    pub detected_t_s: f64,
    /// Change of mass, kg (with a calibration).
    pub delta_kg: Option<f64>,
    /// Its sd, kg.
    pub delta_sd_kg: Option<f64>,
    /// The mass after it: the mass before plus the change, kg.
    pub mass_after_kg: Option<f64>,
    /// Relative change of the ratio.
    pub rel_change: f64,
    /// Its sd.
    pub rel_sd: f64,
    /// The scan statistic (chi-square scale; its threshold in [`Pipeline::threshold`]).
    pub stat: f64,
}

/// One segment: a stretch of flight of one mass.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Start, s.
    pub t_start_s: f64,
    /// End (the last block so far for the current one), s.
    pub t_end_s: f64,
    /// Fused IV mass (with a calibration).
    pub mass: Option<MassEstimate>,
    /// Ratio and its sd per axis, 1/s.
    pub ratio: Vec<Option<(f64, f64)>>,
}

/// What one closed block produced.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    /// Time, s.
    pub t_s: f64,
    /// The current segment's IV mass fused over axes (None: no valid estimate).
    pub mass: Option<MassEstimate>,
    /// EKF mass fused over axes.
    pub mass_ekf: Option<MassEstimate>,
    /// Change against the reference mass, kg.
    pub change_kg: Option<f64>,
    /// Ratio and its sd per axis from the segment IV, 1/s.
    pub ratio: Vec<Option<(f64, f64)>>,
    /// Start of the current segment, s.
    pub segment_start_s: Option<f64>,
    /// A change decided now.
    pub change: Option<Change>,
    /// Alerts raised now.
    pub alerts: Vec<Alert>,
}

/// The running pipeline.
#[derive(Debug, Clone)]
pub struct Pipeline {
    cfg: PipelineConfig,
    /// Sample time, s.
    ts: f64,
    laws: Option<Vec<DragLaw>>,
    tracker: SegmentTracker,
    ekfs: Vec<Ekf>,
    detector: Detector,
    /// Closed segments, oldest first.
    segments: Vec<Segment>,
    /// The current segment as last solved.
    current: Option<Segment>,
    /// The last flight's last segment, until this flight's is compared with it.
    compare_with: Option<Segment>,
    /// A significant change found at this block of the segment whose time is
    /// not settled yet.
    pending_change: Option<usize>,
    changes: Vec<Change>,
    /// Every method on the last segment of the last flight that ended.
    ended_flight: Option<MethodEstimates>,
    t_s: f64,
}

/// Per method, (ratio, variance) per axis.
pub type MethodEstimates = BTreeMap<Method, Vec<Option<(f64, f64)>>>;

impl Pipeline {
    /// A pipeline at sample time `ts` over `axes` axes (roll, then pitch)
    /// with one calibrated drag law per axis; without laws it estimates
    /// the ratios only.
    pub fn new(
        cfg: PipelineConfig,
        ts: f64,
        axes: usize,
        laws: Option<Vec<DragLaw>>,
    ) -> Result<Self> {
        if axes == 0 || axes > 2 || laws.as_ref().is_some_and(|l| l.len() != axes) {
            return Err(EstimateError::InvalidArgument(format!(
                "{axes} axes with {} drag laws",
                laws.as_ref().map_or(0, |l| l.len())
            )));
        }
        let timing_ok = ts > 0.0 && ts.is_finite() && cfg.window_s >= cfg.min_window_s;
        if !timing_ok {
            return Err(EstimateError::InvalidArgument(format!(
                "sample time {ts} s, window {} s, first segment {} s",
                cfg.window_s, cfg.min_window_s
            )));
        }
        let tracker = SegmentTracker::new(cfg.segments(ts), axes)?;
        let mut ekf_cfg = EkfConfig::paper(ts);
        ekf_cfg.q[2] = cfg.ekf_q_a;
        let ekfs = (0..axes)
            .map(|i| {
                Ekf::new(
                    ekf_cfg,
                    laws.as_ref().map_or(1.0, |l| l[i].ratio_at(l[i].m_ref)),
                )
            })
            .collect();
        Ok(Self {
            detector: Detector::new(cfg.detector),
            tracker,
            cfg,
            ts,
            laws,
            ekfs,
            segments: Vec::new(),
            current: None,
            compare_with: None,
            pending_change: None,
            changes: Vec::new(),
            ended_flight: None,
            t_s: 0.0,
        })
    }

    /// The sample time it runs at, s.
    pub fn sample_time(&self) -> f64 {
        self.ts
    }

    /// Takes over what `old` flew (segments, changes, the flight to compare
    /// the next with): the same vehicle at another IMU rate.
    pub fn continue_from(&mut self, mut old: Pipeline) {
        old.break_segment();
        self.segments = old.segments;
        self.changes = old.changes;
        self.compare_with = old.compare_with;
        self.ended_flight = old.ended_flight;
    }

    /// The data so far is another flight (a gap or a landing): the segment
    /// ends; the next flight's first segment is compared with it.
    pub fn break_segment(&mut self) {
        if self.current.is_some() {
            // what the summary reports once the flight is over
            self.ended_flight = Some(self.method_estimates());
        }
        if let Some(seg) = self.current.take() {
            if seg.mass.is_some() || seg.ratio.iter().any(|r| r.is_some()) {
                self.compare_with = Some(seg.clone());
            }
            self.segments.push(seg);
        }
        self.tracker.new_flight();
        self.pending_change = None;
        for ekf in &mut self.ekfs {
            ekf.restart_kinematics();
        }
    }

    /// Feeds one sample (one entry per axis) at time `t_s`; returns an output
    /// when a block closed and the segment has an estimate to publish.
    pub fn push(&mut self, t_s: f64, axes: &[AxisSample]) -> Option<Output> {
        for (ekf, s) in self.ekfs.iter_mut().zip(axes) {
            ekf.update(s.gyro, s.accel);
        }
        self.t_s = t_s;
        if !self.tracker.push(t_s, axes) || !self.tracker.publishable() {
            return None;
        }
        Some(self.decide())
    }

    /// The sensor time of the sample expected to close the open block
    /// (the next decision), s: lets a caller hand samples over once per
    /// decision instead of once per sample.
    pub fn next_decision_s(&self) -> f64 {
        self.t_s + self.tracker.samples_to_block_end() as f64 * self.ts
    }

    /// The statistic a change must exceed (chi-square scale).
    pub fn threshold(&self) -> f64 {
        self.tracker.threshold()
    }

    fn decide(&mut self) -> Output {
        let t = self.t_s;
        let mut ratios = self.tracker.ratios();
        let mut change = self.scan_for_change(&ratios);
        if change.is_some() {
            ratios = self.tracker.ratios();
        }
        let mass = self.fused_mass(&ratios);
        let start = self.tracker.block_start_s(0);
        self.current = Some(Segment {
            t_start_s: start.unwrap_or(t),
            t_end_s: t,
            mass,
            ratio: ratios
                .iter()
                .map(|r| r.as_ref().map(|r| (r.a, r.sd())))
                .collect(),
        });
        if change.is_none() {
            change = self.compare_flights();
        }
        let mut alerts = Vec::new();
        if let Some(c) = change {
            self.changes.push(c);
            let pc = c
                .delta_kg
                .zip(c.delta_sd_kg)
                .zip(c.mass_after_kg)
                .map(|((d, sd), m)| PayloadChange {
                    delta_kg: d,
                    delta_sd_kg: sd,
                    mass_kg: m,
                });
            if let Some(a) = pc.and_then(|pc| self.detector.payload(t, &pc)) {
                alerts.push(a);
            }
        }
        if self.laws.is_some() {
            let land = self.land_mass(&ratios);
            alerts.extend(self.detector.evaluate(t, land));
        }
        let m_ref = self.laws.as_ref().map(|l| l[0].m_ref);
        Output {
            t_s: t,
            mass,
            mass_ekf: self.ekf_mass(),
            change_kg: mass.zip(m_ref).map(|(m, r)| m.mass - r),
            ratio: self
                .current
                .as_ref()
                .map(|s| s.ratio.clone())
                .unwrap_or_default(),
            segment_start_s: start,
            change,
            alerts,
        }
    }

    /// Step 2: a change in the segment, decided, and the segment split there.
    fn scan_for_change(&mut self, ratios: &[Option<RunRatio>]) -> Option<Change> {
        let c = self.tracker.candidate(ratios);
        // no sign of a change at three sd: the segment may teach its noise scale
        self.tracker
            .learn(ratios, c.as_ref().is_none_or(|c| c.stat < CLEAN_STAT));
        let c = c?;
        self.pending_change = None;
        if c.stat <= self.tracker.threshold() {
            return None;
        }
        if !c.settled {
            // significant, but a later split fits better: the segment waits,
            // LAND NOW may already decide on the data after this split
            self.pending_change = Some(c.block);
            return None;
        }
        // the two parts solved on their own: the part before as it stands,
        // the part after by the split itself (a fresh pass from the change,
        // so that the prefilter's memory of the pre-change flight is
        // absorbed by its initial-condition terms: solved inside the old
        // pass, it pulled a +127 g change halfway back); the split is kept
        // only if the change holds
        let mut split = self.tracker.clone();
        let before: Vec<Option<RunRatio>> = (0..ratios.len())
            .map(|i| self.tracker.ratio_between(i, 0, c.block))
            .collect();
        split.split(c.block).ok()?;
        let after = split.ratios();
        if !self.confirmed(&before, &after) {
            return None;
        }
        let pair = |exact: &Option<RunRatio>, r: &Option<RunRatio>, p: Option<(f64, f64)>| {
            exact.as_ref().map(|e| (e.a, e.sd())).or_else(|| {
                r.as_ref()
                    .zip(p)
                    .map(|(r, (d, v))| (r.a + d, v.max(0.0).sqrt()))
            })
        };
        let pairs = |exact: &[Option<RunRatio>], part: fn(&Parts) -> (f64, f64)| {
            (0..ratios.len())
                .map(|i| pair(&exact[i], &ratios[i], c.parts[i].as_ref().map(part)))
                .collect::<Vec<_>>()
        };
        let b_pairs = pairs(&before, |p| (p.before, p.var_before));
        let a_pairs = pairs(&after, |p| (p.after, p.var_after));
        let delta = self.mass_change_of(&b_pairs, &a_pairs);
        if !self.worth_reporting(delta, c.rel_change, c.rel_sd) {
            return None;
        }
        let t_change = self.tracker.block_start_s(c.block)?;
        let t_start = self.tracker.block_start_s(0).unwrap_or(t_change);
        let closed = Segment {
            t_start_s: t_start,
            t_end_s: t_change,
            mass: self.fused_mass(&before),
            ratio: before
                .iter()
                .map(|r| r.as_ref().map(|r| (r.a, r.sd())))
                .collect(),
        };
        self.tracker = split;
        let mass_after_kg = self
            .fused_mass(&after)
            .map(|m| m.mass)
            .or(closed.mass.zip(delta).map(|(m, d)| m.mass + d.0));
        self.segments.push(closed);
        self.compare_with = None;
        Some(Change {
            t_s: t_change,
            detected_t_s: self.t_s,
            delta_kg: delta.map(|d| d.0),
            delta_sd_kg: delta.map(|d| d.1),
            mass_after_kg,
            rel_change: c.rel_change,
            rel_sd: c.rel_sd,
            stat: c.stat,
        })
    }

    /// Step 3: this flight's first segment against the last flight's.
    fn compare_flights(&mut self) -> Option<Change> {
        let last = self.compare_with.as_ref()?;
        let cur = self.current.clone()?;
        let (mut w, mut wr) = (0.0, 0.0);
        let mut before = Vec::new();
        let mut after = Vec::new();
        for (b, a) in last.ratio.iter().zip(&cur.ratio) {
            let (Some(b), Some(a)) = (b, a) else {
                before.push(None);
                after.push(None);
                continue;
            };
            let r = (a.0 - b.0) / b.0;
            let v = (a.1 * a.1 + b.1 * b.1) / (b.0 * b.0);
            w += 1.0 / v;
            wr += r / v;
            before.push(Some(*b));
            after.push(Some(*a));
        }
        if w <= 0.0 {
            return None;
        }
        let r = wr / w;
        let stat = r * r * w;
        if stat <= self.tracker.threshold() {
            return None;
        }
        let delta = self.mass_change_of(&before, &after);
        if !self.worth_reporting(delta, r, (1.0 / w).sqrt()) {
            return None;
        }
        self.compare_with = None;
        let mass_after_kg = cur.mass.map(|m| m.mass);
        Some(Change {
            t_s: cur.t_start_s,
            detected_t_s: self.t_s,
            delta_kg: delta.map(|d| d.0),
            delta_sd_kg: delta.map(|d| d.1),
            mass_after_kg,
            rel_change: r,
            rel_sd: (1.0 / w).sqrt(),
            stat,
        })
    }

    /// The scan's first-order parts confirmed by solving them: the two
    /// parts' own IV ratios and stated variances must differ by at least
    /// half the threshold's statistic too. This is a check of the
    /// linearisation (a part whose information share it gets wrong makes a
    /// large statistic from nothing), not a second test at full strength:
    /// a short part's stated variance is conservative by 15 to 20 %.
    fn confirmed(&self, before: &[Option<RunRatio>], after: &[Option<RunRatio>]) -> bool {
        let (mut w, mut wr) = (0.0, 0.0);
        for (b, a) in before.iter().zip(after) {
            let (Some(b), Some(a)) = (b, a) else {
                continue;
            };
            let r = (a.a - b.a) / b.a;
            let v = (a.var + b.var) / (b.a * b.a);
            w += 1.0 / v;
            wr += r / v;
        }
        w > 0.0 && (wr / w).powi(2) * w > 0.5 * self.tracker.threshold()
    }

    /// A significant change is reported (and splits the segment) when it is
    /// at least the smallest change worth reporting and known to within
    /// it: a change whose sd exceeds the step says more about the noise
    /// than about the payload (model mismatch, gusts).
    fn worth_reporting(&self, delta: Option<(f64, f64)>, rel: f64, rel_sd: f64) -> bool {
        match delta {
            Some((d, sd)) => {
                let step = self.cfg.detector.payload_step_kg;
                d.abs() >= step && sd <= step
            }
            None => {
                let step = self.cfg.min_relative_change;
                self.laws.is_none() && rel.abs() >= step && rel_sd <= step
            }
        }
    }

    /// The mass change between two sets of per-axis ratios `(a, sd)` and its
    /// sd from the ratios alone (the calibration's own uncertainty moves
    /// both masses alike), fused over axes.
    fn mass_change_of(
        &self,
        before: &[Option<(f64, f64)>],
        after: &[Option<(f64, f64)>],
    ) -> Option<(f64, f64)> {
        let laws = self.laws.as_ref()?;
        let mut deltas = Vec::new();
        for ((law, b), a) in laws.iter().zip(before).zip(after) {
            let (Some(b), Some(a)) = (b, a) else { continue };
            let (Ok(mb), Ok(ma)) = (law.mass(b.0, 0.0), law.mass(a.0, 0.0)) else {
                continue;
            };
            let k = 1.0 / (1.0 - law.gamma);
            let var = (k * mb.mass * b.1 / b.0).powi(2) + (k * ma.mass * a.1 / a.0).powi(2);
            deltas.push(MassEstimate {
                mass: ma.mass - mb.mass,
                var,
            });
        }
        fuse(&deltas).map(|d| (d.mass, d.sd()))
    }

    /// The mass LAND NOW is decided on: the segment's; right after a change
    /// the segment without its first block (the block the scan chose as
    /// the change time is the one its choice biases most), and nothing
    /// while that part is too short to solve.
    fn land_mass(&self, ratios: &[Option<RunRatio>]) -> Option<MassEstimate> {
        let n = self.tracker.blocks();
        let window = (self.cfg.window_s / self.cfg.solve_every_s).round() as usize;
        let from = match self.pending_change {
            // a significant change whose time is not settled yet: the data
            // after the earliest split it makes significant (any pre-change
            // data in it pulls the mass back, so this errs on the late side)
            Some(j) => j + 1,
            None if self.tracker.after_change() && n < window => 1,
            None => return self.fused_mass(ratios),
        };
        let guarded: Vec<Option<RunRatio>> = (0..ratios.len())
            .map(|i| self.tracker.ratio_between(i, from, n))
            .collect();
        self.fused_mass(&guarded)
    }

    fn fused_mass(&self, ratios: &[Option<RunRatio>]) -> Option<MassEstimate> {
        let laws = self.laws.as_ref()?;
        let masses: Vec<MassEstimate> = laws
            .iter()
            .zip(ratios)
            .filter_map(|(law, r)| r.as_ref().and_then(|r| law.mass(r.a, r.var).ok()))
            .collect();
        fuse(&masses)
    }

    fn ekf_mass(&self) -> Option<MassEstimate> {
        let laws = self.laws.as_ref()?;
        let masses: Vec<MassEstimate> = laws
            .iter()
            .zip(&self.ekfs)
            .filter_map(|(law, ekf)| law.mass(ekf.a(), ekf.var_a()).ok())
            .collect();
        fuse(&masses)
    }

    /// Every method over the current segment of every axis, as (ratio,
    /// variance): the segment IV (`ivb`, what the pipeline publishes), the
    /// paper IV (no constant) and LS on the same blocks, and the EKF as the
    /// pipeline runs it. Between flights: those of the flight that ended.
    pub fn method_estimates(&self) -> MethodEstimates {
        let seg = self.current.as_ref();
        if let (None, Some(ended)) = (seg, &self.ended_flight) {
            return ended.clone();
        }
        let mut out = MethodEstimates::new();
        for (i, (ls, paper)) in self.tracker.other_methods().into_iter().enumerate() {
            let ivb = seg
                .and_then(|s| s.ratio.get(i).copied().flatten())
                .map(|(a, sd)| (a, sd * sd));
            out.entry(Method::Ivb).or_default().push(ivb);
            out.entry(Method::Iv)
                .or_default()
                .push(paper.map(|p| (p.a, p.var)));
            out.entry(Method::Ls).or_default().push(ls);
            let e = &self.ekfs[i];
            out.entry(Method::Ekf)
                .or_default()
                .push(seg.is_some().then(|| (e.a(), e.var_a())));
        }
        out
    }

    /// Closed segments and the current one, oldest first.
    pub fn segments(&self) -> Vec<Segment> {
        self.segments.iter().chain(&self.current).cloned().collect()
    }

    /// Every change decided so far.
    pub fn changes(&self) -> &[Change] {
        &self.changes
    }

    /// The calibrated drag laws, if any.
    pub fn laws(&self) -> Option<&[DragLaw]> {
        self.laws.as_deref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detect::Severity;
    use crate::sim::{PayloadStep, Scenario, simulate};

    fn run_flight(payload: Option<PayloadStep>, seed: u64) -> (Vec<Output>, Pipeline) {
        let cfg = crate::settings::defaults();
        let mut cal = Scenario::paper(0.455, seed);
        cal.pitch = true;
        let ccfg = crate::settings::calibrate(&cfg, None);
        let laws =
            crate::calibrate::calibrate_samples("cal", 0.455, simulate(&cal).samples(), &ccfg, 0)
                .unwrap()
                .laws();
        let mut s = Scenario::paper(0.455, seed + 100).with_duration(60.0);
        s.pitch = true;
        s.payload = payload;
        let f = simulate(&s);
        let mut pipe = Pipeline::new(crate::settings::pipeline(&cfg), s.ts, 2, Some(laws)).unwrap();
        let out = f
            .samples()
            .iter()
            .filter_map(|x| pipe.push(x.sensor_s, &x.axes))
            .collect();
        (out, pipe)
    }

    /// GIVEN a calibrated vehicle WHEN it flies unchanged THEN no alert, one
    /// segment, and the mass stays within its stated uncertainty.
    #[test]
    fn unchanged_flight_is_quiet_and_right() {
        let (out, pipe) = run_flight(None, 21);
        let alerts: Vec<_> = out.iter().flat_map(|o| o.alerts.clone()).collect();
        assert!(
            alerts.iter().all(|a| a.severity == Severity::Info),
            "{alerts:?}"
        );
        assert!(pipe.changes().is_empty(), "{:?}", pipe.changes());
        assert_eq!(pipe.segments().len(), 1);
        let last = out.last().unwrap().mass.unwrap();
        assert!((last.mass - 0.455).abs() < 4.0 * last.sd(), "{last:?}");
    }

    /// GIVEN a 127 g pick-up at 25 s WHEN tracked THEN the change is found
    /// near 25 s, a payload warning and LAND NOW (582 g > 550 g) follow it,
    /// nothing comes before it, and the new segment starts at the change.
    #[test]
    fn payload_pick_up_raises_warning_then_land_now() {
        let (out, pipe) = run_flight(
            Some(PayloadStep {
                at_s: 25.0,
                kg: 0.127,
            }),
            22,
        );
        let alerts: Vec<_> = out.iter().flat_map(|o| o.alerts.clone()).collect();
        assert!(
            alerts
                .iter()
                .all(|a| a.t_s > 25.0 || a.severity == Severity::Info),
            "{alerts:?}"
        );
        let warn = alerts.iter().find(|a| a.severity == Severity::Warning);
        assert!(warn.is_some_and(|w| w.t_s < 35.0), "{alerts:?}");
        let land = alerts.iter().find(|a| a.severity == Severity::Critical);
        assert!(land.is_some_and(|w| w.t_s < 40.0), "{alerts:?}");
        let c = pipe.changes()[0];
        assert!((c.t_s - 25.0).abs() <= 2.0, "{c:?}");
        assert!(
            (c.delta_kg.unwrap() - 0.127).abs() < 4.0 * c.delta_sd_kg.unwrap(),
            "{c:?}"
        );
        let last = out.last().unwrap().mass.unwrap();
        assert!((last.mass - 0.582).abs() < 4.0 * last.sd(), "{last:?}");
        assert_eq!(pipe.segments().len(), 2);
    }
}
