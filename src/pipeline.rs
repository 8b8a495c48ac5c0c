//! The one estimation path the demo, replay and the daemon drive: samples
//! in, estimates and alerts out. This file orchestrates; each decision is
//! made by a part of [`crate::decide`], where its equations are.
//!
//! Per sample, each axis's EKF is updated inline and the sample goes into
//! the segment estimator's open block ([`crate::estimate::segments`]).
//! Every closed block (`solve_every_s`):
//!
//! 1. the IV over the current segment (all usable data since take-off or
//!    since the last change, capped at `max_segment_s`) gives the ratio per
//!    axis; the calibrated drag law of each axis makes it a mass, fused
//!    over axes by the variances ([`crate::decide::mass_map`]);
//! 2. the change scan looks for a change time in the last `window_s`; one
//!    whose statistic `T = r^2 w` exceeds the threshold of the configured
//!    false-alarm rate, that the parts solved on their own confirm, and
//!    whose size is at least `payload_step_kg` splits the segment there and
//!    is reported with the change and its sd
//!    ([`crate::decide::change_decider`]);
//! 3. a new flight's first segment is compared with the last flight's, so
//!    that a payload picked up on the ground is reported at take-off;
//! 4. the detector decides LAND NOW on the segment's mass.
//!
//! The history is [`crate::decide::history`]'s. The clock is the samples'
//! own time, so a replay decides exactly as the daemon.

use crate::decide::change_decider::ChangeDecider;
use crate::decide::history::History;
use crate::decide::mass_map::MassMap;
pub use crate::decide::pipeline_config::PipelineConfig;
use crate::decide::record::published_all;
pub use crate::decide::record::{Change, Output, Segment};
use crate::detect::Detector;
use crate::drag_law::DragLaw;
use crate::error::Result;
use crate::estimate::ekf::{Ekf, EkfConfig};
pub use crate::estimate::method_estimates::MethodEstimates;
use crate::estimate::method_estimates::method_estimates;
use crate::estimate::segments::SegmentTracker;
pub use crate::sample::AxisSample;

/// The running pipeline.
#[derive(Debug, Clone)]
pub struct Pipeline {
    /// Sample time, s.
    ts: f64,
    masses: MassMap,
    tracker: SegmentTracker,
    ekfs: Vec<Ekf>,
    decider: ChangeDecider,
    detector: Detector,
    history: History,
    t_s: f64,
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
        self.history.continue_from(old.history);
    }

    /// The data so far is another flight (a gap or a landing): the segment
    /// ends; the next flight's first segment is compared with it.
    pub fn break_segment(&mut self) {
        let (tracker, ekfs) = (&self.tracker, &self.ekfs);
        // what the summary reports once the flight is over
        self.history
            .end_flight(|seg| method_estimates(Some(&seg.ratio), tracker.other_methods(), ekfs));
        self.tracker.new_flight();
        self.decider.new_flight();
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
            if let Some(a) = c.payload().and_then(|pc| self.detector.payload(t, &pc)) {
                alerts.push(a);
            }
        }
        if self.masses.calibrated() {
            let land = self.decider.land_mass(&self.tracker, &self.masses, mass);
            alerts.extend(self.detector.evaluate(t, land));
        }
        Output {
            t_s: t,
            mass,
            mass_ekf: self.masses.ekf(&self.ekfs),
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
    /// ([`method_estimates`]). Between flights: those of the flight that
    /// ended.
    pub fn method_estimates(&self) -> MethodEstimates {
        let seg = self.history.current();
        if let (None, Some(ended)) = (seg, self.history.ended_flight()) {
            return ended.clone();
        }
        let ivb = seg.map(|s| s.ratio.as_slice());
        method_estimates(ivb, self.tracker.other_methods(), &self.ekfs)
    }

    /// Closed segments and the current one, oldest first.
    pub fn segments(&self) -> Vec<Segment> {
        self.history.segments()
    }

    /// Every change decided so far.
    pub fn changes(&self) -> &[Change] {
        self.history.changes()
    }

    /// The calibrated drag laws, if any.
    pub fn laws(&self) -> Option<&[DragLaw]> {
        self.masses.laws()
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
            (c.delta.unwrap().mass - 0.127).abs() < 4.0 * c.delta.unwrap().sd(),
            "{c:?}"
        );
        let last = out.last().unwrap().mass.unwrap();
        assert!((last.mass - 0.582).abs() < 4.0 * last.sd(), "{last:?}");
        assert_eq!(pipe.segments().len(), 2);
    }
}
