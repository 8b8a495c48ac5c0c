//! The one estimation path the demo, replay and the daemon drive: samples
//! in, estimates and alerts out. This file orchestrates; each decision is
//! made by a part of [`crate::decide`], where its equations are.
//!
//! Per sample, each axis's EKF is updated inline and the sample goes into
//! the segment estimator's open block ([`crate::estimate::segments`]).
//! Every closed block (`solve_every_s`):
//!
//! 1. the IV over the segment (capped at `max_segment_s`) gives the ratio per
//!    axis, pooled over the span ([`crate::decide::pooled_segments`]), a mass
//!    by each axis's drag law, fused over axes ([`crate::decide::mass_map`]);
//! 2. the change scan looks for a change in the last `window_s`; one whose
//!    `T = r^2 w` exceeds the threshold, that the parts solved alone confirm,
//!    of at least `payload_step_kg`, splits the segment and is reported
//!    ([`crate::decide::change_decider`]);
//! 3. a new flight's first segment is compared with the last flight's; 4. LAND NOW.
//!
//! Where the samples carry the vertical channel, the thrust channel runs beside
//! it on every sample ([`crate::decide::thrust_decider`]): a step it decides is
//! a payload (reported at once, the drag segment split at it) or a loss of
//! thrust (said so, never a payload); after a payload, LAND NOW decides at each
//! of its blocks on its mass fused with the drag channel's. The clock is the
//! samples' own time, so a replay decides exactly as the daemon.

use crate::decide::change_decider::ChangeDecider;
use crate::decide::history::History;
use crate::decide::mass_map::MassMap;
pub use crate::decide::pipeline_config::PipelineConfig;
use crate::decide::record::published_all;
pub use crate::decide::record::{Change, Channel, Output, Segment};
use crate::decide::thrust_decider::{ThrustDecider, split_pending};
use crate::detect::{Alert, Detector};
use crate::drag_law::{DragLaw, MassEstimate};
use crate::error::Result;
use crate::estimate::ekf::{Ekf, EkfConfig};
use crate::estimate::fuse::Gaussian;
pub use crate::estimate::method_estimates::MethodEstimates;
use crate::estimate::method_estimates::method_estimates;
use crate::estimate::segments::SegmentTracker;
use crate::estimate::thrust::{ThrustCalibration, ThrustConfig};
pub use crate::sample::AxisSample;
use crate::sample::FlightSample;

/// The running pipeline.
#[derive(Debug, Clone)]
pub struct Pipeline {
    ts: f64, // sample time, s
    masses: MassMap,
    tracker: SegmentTracker,
    ekfs: Vec<Ekf>,
    decider: ChangeDecider,
    detector: Detector,
    history: History,
    t_s: f64,
    thrust: Option<ThrustDecider>,
    /// A thrust change at which the drag segment is still to be split, s.
    split_at_s: Option<f64>,
}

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
        let masses = MassMap::new(laws, axes)?;
        cfg.check_timing(ts)?;
        let tracker = SegmentTracker::new(cfg.segments(ts), axes)?;
        let mut ekf_cfg = EkfConfig::paper(ts);
        ekf_cfg.q[2] = cfg.ekf_q_a;
        let ekfs = (0..axes)
            .map(|i| Ekf::new(ekf_cfg, masses.start_ratio(i)))
            .collect();
        Ok(Self {
            detector: Detector::new(cfg.detector),
            decider: ChangeDecider::new(&cfg, axes),
            tracker,
            ts,
            masses,
            ekfs,
            history: History::default(),
            t_s: 0.0,
            thrust: None,
            split_at_s: None,
        })
    }

    /// The same with the thrust channel beside the drag channel, for samples
    /// that carry the vertical channel (absolute with a calibration `cal`).
    pub fn with_thrust(
        mut self,
        cfg: ThrustConfig,
        cal: Option<ThrustCalibration>,
    ) -> Result<Self> {
        self.thrust = Some(ThrustDecider::new(cfg, cal)?);
        Ok(self)
    }

    /// The sample time it runs at, s.
    pub fn sample_time(&self) -> f64 {
        self.ts
    }

    /// Takes over what `old` flew (segments, changes, the last flight): the
    /// same vehicle at another IMU rate.
    pub fn continue_from(&mut self, mut old: Pipeline) {
        old.break_segment();
        self.history.continue_from(old.history);
    }

    /// The data so far is another flight (a gap or a landing): the segment
    /// ends; the next flight's first segment is compared with it.
    pub fn break_segment(&mut self) {
        let (tracker, ekfs) = (&self.tracker, &self.ekfs);
        self.history
            .end_flight(|seg| method_estimates(Some(&seg.ratio), tracker.other_methods(), ekfs));
        self.tracker.new_flight();
        self.decider.new_flight();
        self.split_at_s = None;
        if let Some(t) = self.thrust.as_mut() {
            t.new_flight();
        }
        for ekf in &mut self.ekfs {
            ekf.restart_kinematics();
        }
    }

    /// A disarm: [`Pipeline::break_segment`], and the next segment starts a span.
    pub fn end_flight(&mut self) {
        self.break_segment();
        self.history.end_span();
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

    /// One flight sample through both channels (the thrust channel where
    /// there is one): an output when either decided something.
    pub fn push_sample(&mut self, s: &FlightSample) -> Option<Output> {
        let axes = self.ekfs.len().min(s.axes.len());
        match self.push_thrust(s) {
            None => self.push(s.sensor_s, &s.axes[..axes]),
            t => Output::merged(self.push(s.sensor_s, &s.axes[..axes]), t),
        }
    }

    /// The thrust channel on one sample ([`ThrustDecider::decide`]).
    fn push_thrust(&mut self, s: &FlightSample) -> Option<Output> {
        let seg = self.history.current();
        let calibrated = self.masses.calibrated();
        let thrust = self.thrust.as_mut()?;
        let d = thrust.decide(s, seg, &self.decider, &mut self.detector, calibrated)?;
        if let Some(c) = d.change {
            self.history.record(c);
            self.split_at_s = Some(c.t_s);
        }
        let seg = self.history.current();
        let mass = d.landing.or(self
            .history
            .span_mass(&self.masses, seg.and_then(|c| c.mass)));
        let ratio = seg.map(|c| c.ratio.clone()).unwrap_or_default();
        let start = seg.map(|c| c.t_start_s);
        Some(self.output(s.sensor_s, mass, ratio, start, d.change, d.alerts))
    }

    /// The sensor time of the sample expected to close the open block (the
    /// next decision), s: a caller hands samples over once per decision.
    pub fn next_decision_s(&self) -> f64 {
        self.t_s + self.tracker.samples_to_block_end() as f64 * self.ts
    }

    /// The statistic a change must exceed (chi-square scale).
    pub fn threshold(&self) -> f64 {
        self.tracker.threshold()
    }

    fn decide(&mut self) -> Output {
        let t = self.t_s;
        let (tracker, masses) = (&mut self.tracker, &self.masses);
        split_pending(&mut self.split_at_s, tracker, masses, &mut self.history);
        let mut ratios = self.tracker.ratios();
        let split = self
            .decider
            .scan(&mut self.tracker, &ratios, &self.masses, t);
        let mut change = split.map(|s| {
            self.history.split(s.closed);
            ratios = self.tracker.ratios();
            s.change
        });
        let mass = self.masses.fused(&ratios);
        let start = self.tracker.block_start_s(0);
        let ratio = published_all(&ratios);
        self.history.set_current(Segment {
            t_start_s: start.unwrap_or(t),
            t_end_s: t,
            mass,
            ratio: ratio.clone(),
        });
        if change.is_none()
            && let Some((last, cur)) = self.history.to_compare()
        {
            let thr = self.tracker.threshold();
            change = self
                .decider
                .between_flights(last, cur, thr, &self.masses, t);
            if change.is_some() {
                self.history.compared();
            }
        }
        let mut alerts = Vec::new();
        if let Some(c) = change {
            self.history.record(c);
            alerts.extend(c.payload().and_then(|pc| self.detector.payload(t, &pc)));
        }
        let mass = self.history.span_mass(&self.masses, mass);
        let seg = self.history.current();
        let landing = self.thrust.as_ref().and_then(|th| th.mass_with_drag(seg));
        // with the thrust channel's mass, LAND NOW decides at its blocks
        if self.masses.calibrated() && landing.is_none() {
            let land = self.decider.land_mass(&self.tracker, &self.masses, mass);
            alerts.extend(self.detector.evaluate(t, land));
        }
        self.output(t, landing.or(mass), ratio, start, change, alerts)
    }

    /// The output of a decision at `t`.
    fn output(
        &self,
        t: f64,
        mass: Option<MassEstimate>,
        ratio: Vec<Option<Gaussian>>,
        start: Option<f64>,
        change: Option<Change>,
        alerts: Vec<Alert>,
    ) -> Output {
        Output {
            t_s: t,
            mass,
            mass_ekf: self.masses.ekf(&self.ekfs),
            mass_thrust: self.thrust.as_ref().and_then(ThrustDecider::mass_now),
            change_kg: mass.and_then(|m| self.masses.above_reference(m)),
            ratio,
            segment_start_s: start,
            change,
            alerts,
            too_little_manoeuvring: self.masses.calibrated()
                && self.detector.too_little_manoeuvring(),
        }
    }

    /// Every method over the current segment of every axis
    /// ([`method_estimates`]); between flights, those of the flight that ended.
    pub fn method_estimates(&self) -> MethodEstimates {
        let seg = self.history.current();
        if let (None, Some(ended)) = (seg, self.history.ended_flight()) {
            return ended.clone();
        }
        let ivb = seg.map(|s| s.ratio.as_slice());
        method_estimates(ivb, self.tracker.other_methods(), &self.ekfs)
    }

    /// What it flew: segments, changes, the spans pooled.
    pub fn history(&self) -> &History {
        &self.history
    }

    /// Closed segments and the current one, oldest first.
    pub fn segments(&self) -> Vec<Segment> {
        self.history.segments()
    }

    /// Every change decided so far.
    pub fn changes(&self) -> &[Change] {
        self.history.changes()
    }

    /// The thrust channel, where there is one.
    pub fn thrust(&self) -> Option<&ThrustDecider> {
        self.thrust.as_ref()
    }

    /// The calibrated drag laws, if any.
    pub fn laws(&self) -> Option<&[DragLaw]> {
        self.masses.laws()
    }
}
