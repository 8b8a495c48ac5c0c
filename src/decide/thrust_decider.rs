//! The thrust channel's decisions: a step the thrust tracker decided in
//! `y = ln(thrust command) - ln(f_z)` ([`crate::estimate::thrust`]) read
//! as a payload or as a loss of thrust, and the mass after a payload for
//! LAND NOW.
//!
//! A step `l = ln(m_after / m_before)` in `y` is either mass (a payload:
//! every motor's command rises alike, their shares of the collective stay)
//! or thrust per command (a damaged propeller, a failing motor: the motor
//! that lost thrust is driven harder to hold attitude, its share moves).
//! So the step is a **thrust loss** when the motors' shares moved at the
//! same time: the imbalance test decided, or its statistic is at least
//! half its threshold and the loss it implies explains at least half the
//! step in `y`. Otherwise it is a **payload**, sized on the mass before it
//! (`m0`: the drag channel's segment before the change, with its sd, fused
//! by inverse variance with the thrust channel's absolute mass of the
//! regime the step closed where a thrust calibration makes one,
//! [`MassMap::with_thrust`]):
//!
//! ```text
//! dm   = m0 (e^l - 1)
//! V(dm) = (m0 e^l)^2 V(l) + (e^l - 1)^2 V(m0)
//! ```
//!
//! After a payload the mass is `m = m0 e^(l_now)` (the step refined as its
//! regime grows), `V(m) = m^2 (V(l_now) + V(m0) / m0^2)`; LAND NOW decides
//! on it fused by inverse variance with the drag channel's new segment
//! (other data, independent errors). While a thrust loss is in force the
//! thrust channel says nothing about the mass.

use super::change_decider::ChangeDecider;
use super::history::History;
use super::mass_map::MassMap;
use super::record::{Change, Channel, Segment, published};
use crate::detect::{Alert, Detector};
use crate::drag_law::MassEstimate;
use crate::error::Result;
use crate::estimate::fuse::{Gaussian, fuse};
use crate::estimate::segment_solve::RunRatio;
use crate::estimate::segments::SegmentTracker;
use crate::estimate::thrust::tracker::ThrustChange;
use crate::estimate::thrust::{ThrustCalibration, ThrustConfig, ThrustOutput, ThrustTracker};
use crate::sample::FlightSample;

/// What the thrust channel decided at a block.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ThrustEvent {
    /// A payload change (the mass moved).
    Payload(Change),
    /// Thrust per command fell (or rose): not a payload.
    Loss {
        /// Sensor time of the step, s.
        t_s: f64,
        /// Relative change of thrust per command, `e^-l - 1`, with its variance.
        thrust_change: Gaussian,
        /// The motor whose share moved.
        motor: usize,
    },
}

/// The mass before the last payload and the step since.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Anchor {
    before: MassEstimate,
    step: Gaussian,
    /// Sensor time of the payload's step, s.
    at_s: f64,
}

/// The thrust channel's tracker and the state of its decisions.
#[derive(Debug, Clone)]
pub struct ThrustDecider {
    tracker: ThrustTracker,
    anchor: Option<Anchor>,
    loss: bool,
    last: Option<ThrustOutput>,
}

/// What one thrust block decided, for the pipeline to record and publish.
#[derive(Debug, Clone, PartialEq)]
pub struct ThrustDecision {
    /// A payload change worth reporting.
    pub change: Option<Change>,
    /// Its warning, a thrust-loss warning, LAND NOW.
    pub alerts: Vec<Alert>,
    /// The mass LAND NOW decided on ([`ThrustDecider::mass_with_drag`]).
    pub landing: Option<MassEstimate>,
}

impl ThrustDecider {
    /// A decider on a tracker with settings `cfg`, absolute where a
    /// thrust calibration `cal` is given (a flight without one decides as
    /// the relative track alone).
    pub fn new(cfg: ThrustConfig, cal: Option<ThrustCalibration>) -> Result<Self> {
        let tracker = match cal {
            Some(c) => ThrustTracker::with_calibration(cfg, c)?,
            None => ThrustTracker::new(cfg)?,
        };
        Ok(Self {
            tracker,
            anchor: None,
            loss: false,
            last: None,
        })
    }

    /// The tracker's latest block output.
    pub fn last(&self) -> Option<&ThrustOutput> {
        self.last.as_ref()
    }

    /// The threshold of the tracker's change test (chi-square scale).
    pub fn threshold(&self) -> f64 {
        self.tracker.threshold()
    }

    /// A new flight: what the last payload anchored is gone with it.
    pub fn new_flight(&mut self) {
        self.anchor = None;
        self.loss = false;
    }

    /// What the closed block `o` decided: a step read as a loss of thrust
    /// or a payload (module docs). `mass_before` is the drag channel's
    /// mass of the data before now, asked only for a payload's size.
    fn event(
        &mut self,
        o: &ThrustOutput,
        mass_before: impl FnOnce() -> Option<MassEstimate>,
    ) -> Option<ThrustEvent> {
        let c = o.change?;
        if let Some(motor) = thrust_loss(o, &c) {
            self.loss = true;
            self.anchor = None;
            let l = c.log_change;
            return Some(ThrustEvent::Loss {
                t_s: c.at_s,
                thrust_change: Gaussian::new(
                    (-l.mean).exp() - 1.0,
                    (-l.mean).exp().powi(2) * l.var,
                ),
                motor,
            });
        }
        if self.loss {
            // a step while a loss is in force: the loss's regime moved, not the mass
            return None;
        }
        let before = self
            .mass_now()
            .or_else(|| MassMap::with_thrust(mass_before(), c.absolute_before));
        let delta = before.map(|m0| {
            let l = c.log_change;
            let g = l.mean.exp();
            MassEstimate {
                mass: m0.mass * (g - 1.0),
                var: (m0.mass * g).powi(2) * l.var + (g - 1.0).powi(2) * m0.var,
            }
        });
        if let Some(m0) = before {
            self.anchor = Some(Anchor {
                before: m0,
                step: c.log_change,
                at_s: c.at_s,
            });
        }
        Some(ThrustEvent::Payload(Change {
            t_s: c.at_s,
            detected_t_s: o.block.end_s,
            delta,
            mass_after_kg: before.zip(delta).map(|(m, d)| m.mass + d.mass),
            rel_change: c.relative(),
            stat: c.stat,
            channel: Channel::Thrust,
        }))
    }

    /// The mass now by the thrust channel: the mass before the last
    /// payload times the step since (module docs); None before a payload
    /// and while a thrust loss is in force.
    pub fn mass_now(&self) -> Option<MassEstimate> {
        let a = self.anchor.filter(|_| !self.loss)?;
        let m = a.before.mass * a.step.mean.exp();
        Some(MassEstimate {
            mass: m,
            var: m * m * (a.step.var + a.before.var / (a.before.mass * a.before.mass)),
        })
    }

    /// One flight sample and, when it closes a block, that block's
    /// decisions: a payload
    /// worth reporting (`decider`'s test) warned of, a thrust loss said,
    /// and LAND NOW on [`Self::mass_with_drag`] (with a calibration) at
    /// every block once a payload was decided. `seg` is the drag
    /// channel's current segment. None when nothing is to be said.
    pub fn decide(
        &mut self,
        s: &FlightSample,
        seg: Option<&Segment>,
        decider: &ChangeDecider,
        detector: &mut Detector,
        calibrated: bool,
    ) -> Option<ThrustDecision> {
        let o = self.tracker.push(s)?;
        // the last payload's step, refined as its regime grows (at a new
        // step `since_change` is that step's, not the anchored one's)
        if let (Some(a), Some(since), None) = (self.anchor.as_mut(), o.since_change, o.change) {
            a.step = since;
        }
        self.last = Some(o);
        let event = self.event(&o, || seg.and_then(|c| c.mass));
        let t = s.sensor_s;
        let (mut change, mut alerts) = (None, Vec::new());
        match event {
            Some(ThrustEvent::Payload(c))
                if decider.worth_reporting(c.delta, c.rel_change, calibrated) =>
            {
                alerts.extend(c.payload().and_then(|pc| detector.payload(t, &pc)));
                change = Some(c);
            }
            Some(ThrustEvent::Loss { thrust_change, .. }) => {
                alerts.push(detector.thrust_loss(t, thrust_change));
            }
            _ => {}
        }
        let landing = self.mass_with_drag(seg);
        if landing.is_some() && calibrated {
            alerts.extend(detector.evaluate(t, landing));
        }
        (change.is_some() || !alerts.is_empty()).then_some(ThrustDecision {
            change,
            alerts,
            landing,
        })
    }

    /// The mass LAND NOW decides on after a payload the thrust channel
    /// decided: its [`Self::mass_now`] fused by inverse variance with the
    /// drag channel's segment `drag` where that segment holds only data
    /// after the step; None before a payload and during a thrust loss.
    pub fn mass_with_drag(&self, drag: Option<&Segment>) -> Option<MassEstimate> {
        let thrust = self.mass_now()?;
        let at = self.anchor?.at_s;
        match drag
            .filter(|d| d.t_start_s >= at - 1e-9)
            .and_then(|d| d.mass)
        {
            Some(d) => fuse(&[thrust, d]),
            None => Some(thrust),
        }
    }
}

/// The motor whose share moved with the step `c`, when the step is a loss
/// of thrust (module docs).
fn thrust_loss(o: &ThrustOutput, c: &ThrustChange) -> Option<usize> {
    let e = o.imbalance?;
    let strong = e.decided()
        || (e.stat >= 0.5 * e.threshold
            && e.explained_log_change.abs() >= 0.5 * c.log_change.mean.abs());
    (strong || o.imbalance_change).then_some(e.motor)
}

/// What became of splitting the drag channel's segment at a change the
/// thrust channel decided.
#[derive(Debug, Clone, PartialEq)]
pub enum DragSplit {
    /// No closed block starts at or after the change yet: try again at the
    /// next block.
    Wait,
    /// Split before the first block that starts at or after the change (so
    /// that the new segment holds no data of the old mass); the segment
    /// before it, closed (None: the segment already started after it).
    Done(Option<Segment>),
}

/// Splits the drag channel's segment at the change at `t_s` ([`DragSplit`]).
pub fn split_drag_at(tracker: &mut SegmentTracker, masses: &MassMap, t_s: f64) -> DragSplit {
    let Some(i) = (0..tracker.blocks()).find(|&i| {
        tracker
            .block_start_s(i)
            .is_some_and(|start| start >= t_s - 1e-9)
    }) else {
        return DragSplit::Wait;
    };
    if i == 0 {
        return DragSplit::Done(None);
    }
    let before: Vec<Option<RunRatio>> = (0..tracker.axes())
        .map(|a| tracker.ratio_between(a, 0, i))
        .collect();
    let closed = Segment {
        t_start_s: tracker.block_start_s(0).unwrap_or(t_s),
        t_end_s: tracker.block_start_s(i).unwrap_or(t_s),
        mass: masses.fused(&before),
        ratio: before.iter().map(|r| r.as_ref().map(published)).collect(),
    };
    match tracker.split(i) {
        Ok(()) => DragSplit::Done(Some(closed)),
        Err(_) => DragSplit::Done(None),
    }
}

/// Splits the drag segment at the change at `*at_s` the thrust channel
/// decided, once a closed block starts after it ([`split_drag_at`]): the
/// segment before it closed into `history`, `*at_s` cleared.
pub fn split_pending(
    at_s: &mut Option<f64>,
    tracker: &mut SegmentTracker,
    masses: &MassMap,
    history: &mut History,
) {
    if let Some(at) = *at_s
        && let DragSplit::Done(closed) = split_drag_at(tracker, masses, at)
    {
        *at_s = None;
        if let Some(c) = closed {
            history.split(c);
        }
    }
}
