//! Whether the mass changed: inside the flight (the scan, its
//! confirmation, whether it is worth reporting) and between two flights;
//! and which data LAND NOW is decided on while a change is settling.
//!
//! Every test is on the relative change of the ratio pooled over axes,
//! [`crate::estimate::pooled_change`]:
//!
//! ```text
//! r = sum(r_i / v_i) / sum(1 / v_i),   w = sum(1 / v_i),   T = r^2 w
//! ```
//!
//! - **Scan** ([`crate::estimate::change`]): the largest `T` over the
//!   candidate change times of the last `window_s`, on the scan's
//!   first-order parts. It is significant above the threshold of the
//!   configured false-alarm rate per flight hour
//!   ([`SegmentTracker::threshold`]); a segment whose best candidate stays
//!   below [`CLEAN_STAT`] `= 9` (`T = 3^2`: three sd) counts as free of
//!   changes and may teach the tracker its noise scale.
//! - **Confirmation**: the two parts solved on their own (their own IV
//!   ratios and stated variances, `c_i = b_i`) must give `T > threshold /
//!   2`. This checks the linearisation (a part whose information share
//!   the first-order parts get wrong makes a large `T` from nothing); it
//!   is not a second test at full strength because a short part's stated
//!   variance is conservative by 15 to 20 %, which lowers its `T` by a
//!   third: at the full threshold true changes near it would be refused.
//! - **Worth reporting**: with a calibration, the mass change `dm` and its
//!   sd ([`super::mass_map`]) must satisfy `|dm| >= payload_step_kg` and
//!   `sd(dm) <= payload_step_kg`; without one, `|r| >= min_relative_change`
//!   and `sd(r) <= min_relative_change`. A change known less precisely
//!   than the smallest step says more about the noise (model mismatch,
//!   gusts) than about a payload.
//! - **Between flights**: a new flight's first segment (`a_i`) against the
//!   last flight's last (`b_i`): `r_i = (a_i - b_i) / b_i` and
//!   `v_i = (sd(a_i)^2 + sd(b_i)^2) / b_i^2` from the published sd, `T`
//!   against the same threshold, and worth reporting as above. It is dated
//!   at take-off.
//! - **LAND NOW's mass**: the segment's; after a change, while the segment
//!   is shorter than the window, the segment without its first block (the
//!   block the scan chose as the change time is the one its choice biases
//!   most); while a significant change waits for its time to settle at
//!   block `j`, the data from block `j + 1` (pre-change data pulls the mass
//!   back, so this errs on the late side).

use super::mass_map::MassMap;
use super::pipeline_config::PipelineConfig;
use super::record::{Change, Channel, Segment, published};
use crate::drag_law::MassEstimate;
use crate::estimate::change::Parts;
use crate::estimate::fuse::Gaussian;
use crate::estimate::pooled_change::{AxisParts, pool};
use crate::estimate::segment_solve::RunRatio;
use crate::estimate::segments::SegmentTracker;

pub use crate::estimate::change::CLEAN_STAT;

/// A change decided inside the flight and the segment it closed.
#[derive(Debug, Clone, PartialEq)]
pub struct Split {
    /// The change.
    pub change: Change,
    /// The segment before it, closed at the change.
    pub closed: Segment,
}

/// The change decisions and the one piece of state they keep.
#[derive(Debug, Clone)]
pub struct ChangeDecider {
    /// Smallest mass change reported, kg.
    step_kg: f64,
    /// Smallest relative change reported without a calibration.
    min_relative_change: f64,
    /// The scan's window in blocks.
    window_blocks: usize,
    /// Axes flown.
    axes: usize,
    /// A significant change found at this block of the segment whose time
    /// is not settled yet.
    pending: Option<usize>,
}

impl ChangeDecider {
    /// The decider of these settings over `axes` axes.
    pub fn new(cfg: &PipelineConfig, axes: usize) -> Self {
        Self {
            axes,
            step_kg: cfg.detector.payload_step_kg,
            min_relative_change: cfg.min_relative_change,
            window_blocks: (cfg.window_s / cfg.solve_every_s).round() as usize,
            pending: None,
        }
    }

    /// A new flight: no change is pending.
    pub fn new_flight(&mut self) {
        self.pending = None;
    }

    /// A change in the segment, decided: the tracker is then split there
    /// (its next segment starts at the change) and the segment before it
    /// is returned closed. `ratios` are the tracker's over the segment.
    pub fn scan(
        &mut self,
        tracker: &mut SegmentTracker,
        ratios: &[Option<RunRatio>],
        masses: &MassMap,
        now_s: f64,
    ) -> Option<Split> {
        let c = tracker.candidate(ratios);
        // no sign of a change at three sd: the segment may teach its noise scales
        tracker.learn_from_scan(ratios, c.as_ref());
        let c = c?;
        self.pending = None;
        if c.stat <= tracker.threshold() {
            return None;
        }
        if !c.settled {
            // significant, but a later split fits better: the segment waits,
            // LAND NOW may already decide on the data after this split
            self.pending = Some(c.block);
            return None;
        }
        // the two parts solved on their own: the part before as it stands,
        // the part after by the split itself (a fresh pass from the change,
        // so that the prefilter's memory of the pre-change flight is
        // absorbed by its initial-condition terms: solved inside the old
        // pass, it pulled a +127 g change halfway back); the split is kept
        // only if the change holds
        let mut split = tracker.clone();
        let before: Vec<Option<RunRatio>> = (0..ratios.len())
            .map(|i| tracker.ratio_between(i, 0, c.block))
            .collect();
        split.split(c.block).ok()?;
        let after = split.ratios();
        if !confirmed(&before, &after, tracker.threshold()) {
            return None;
        }
        // each part's ratio: solved on its own, else the scan's first-order one
        let part = |solved: &[Option<RunRatio>], pick: fn(&Parts) -> Gaussian| {
            (0..ratios.len())
                .map(|i| {
                    solved[i].as_ref().map(published).or_else(|| {
                        let p = c.parts.get(i).copied().flatten().map(|p| pick(&p));
                        ratios[i]
                            .as_ref()
                            .zip(p)
                            .map(|(r, d)| Gaussian::new(r.a + d.mean, d.var))
                    })
                })
                .collect::<Vec<_>>()
        };
        let delta = masses.change(&part(&before, |p| p.before), &part(&after, |p| p.after));
        if !self.worth_reporting(delta, c.rel_change, masses.calibrated()) {
            return None;
        }
        let t_change = tracker.block_start_s(c.block)?;
        let closed = Segment {
            t_start_s: tracker.block_start_s(0).unwrap_or(t_change),
            t_end_s: t_change,
            mass: masses.fused(&before),
            ratio: before.iter().map(|r| r.as_ref().map(published)).collect(),
        };
        *tracker = split;
        let mass_after_kg = masses
            .fused(&after)
            .map(|m| m.mass)
            .or(closed.mass.zip(delta).map(|(m, d)| m.mass + d.mass));
        let change = Change {
            t_s: t_change,
            detected_t_s: now_s,
            delta,
            mass_after_kg,
            rel_change: c.rel_change,
            stat: c.stat,
            channel: Channel::Drag,
        };
        Some(Split { change, closed })
    }

    /// This flight's first segment `cur` against the last flight's `last`
    /// (module docs), dated at this flight's take-off.
    pub fn between_flights(
        &self,
        last: &Segment,
        cur: &Segment,
        threshold: f64,
        masses: &MassMap,
        now_s: f64,
    ) -> Option<Change> {
        let axes = last.ratio.iter().zip(&cur.ratio).filter_map(|(b, a)| {
            Some(AxisParts {
                before: (*b)?,
                after: (*a)?,
                reference: b.as_ref()?.mean,
            })
        });
        let pooled = pool(axes)?;
        let stat = pooled.stat();
        if stat <= threshold {
            return None;
        }
        let delta = masses.change(&last.ratio, &cur.ratio);
        if !self.worth_reporting(delta, pooled.gaussian(), masses.calibrated()) {
            return None;
        }
        Some(Change {
            t_s: cur.t_start_s,
            detected_t_s: now_s,
            delta,
            mass_after_kg: cur.mass.map(|m| m.mass),
            rel_change: pooled.gaussian(),
            stat,
            channel: Channel::Drag,
        })
    }

    /// A significant change is reported (and splits the segment) when it
    /// is at least the smallest change worth reporting and known to within
    /// it (module docs).
    pub fn worth_reporting(
        &self,
        delta: Option<MassEstimate>,
        rel: Gaussian,
        calibrated: bool,
    ) -> bool {
        match delta {
            Some(d) => d.mass.abs() >= self.step_kg && d.sd() <= self.step_kg,
            None => {
                let step = self.min_relative_change;
                !calibrated && rel.mean.abs() >= step && rel.sd() <= step
            }
        }
    }

    /// The mass LAND NOW is decided on (module docs): `segment`, the
    /// segment's, or that of its later blocks right after a change.
    pub fn land_mass(
        &self,
        tracker: &SegmentTracker,
        masses: &MassMap,
        segment: Option<MassEstimate>,
    ) -> Option<MassEstimate> {
        let n = tracker.blocks();
        let from = match self.pending {
            Some(j) => j + 1,
            None if tracker.after_change() && n < self.window_blocks => 1,
            None => return segment,
        };
        let guarded: Vec<Option<RunRatio>> = (0..self.axes)
            .map(|i| tracker.ratio_between(i, from, n))
            .collect();
        masses.fused(&guarded)
    }
}

/// The parts solved on their own confirm the scan: `T > threshold / 2`
/// (module docs).
fn confirmed(before: &[Option<RunRatio>], after: &[Option<RunRatio>], threshold: f64) -> bool {
    let axes = before.iter().zip(after).filter_map(|(b, a)| {
        let (b, a) = (b.as_ref()?, a.as_ref()?);
        Some(AxisParts {
            before: Gaussian::new(b.a, b.var),
            after: Gaussian::new(a.a, a.var),
            reference: b.a,
        })
    });
    pool(axes).is_some_and(|p| p.stat() > 0.5 * threshold)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drag_law::{DragLaw, ReferenceFlight};

    fn segment(a: f64, sd: f64, t_start_s: f64) -> Segment {
        Segment {
            t_start_s,
            t_end_s: t_start_s + 60.0,
            mass: None,
            ratio: vec![Some(Gaussian::new(a, sd * sd))],
        }
    }

    fn masses() -> MassMap {
        let flight = ReferenceFlight {
            mass: 0.455,
            a: 0.8,
            var_a: 1e-6,
        };
        MassMap::new(Some(vec![DragLaw::from_one(flight, 0.0).unwrap()]), 1).unwrap()
    }

    /// GIVEN two flights at one ratio THEN no change; GIVEN the second at
    /// the ratio of 127 g more THEN a change of 127 g dated at its
    /// take-off, with `T = r^2 w` and the delta method's variance.
    #[test]
    fn between_flights_finds_a_pick_up_on_the_ground() {
        let cfg = crate::settings::pipeline(&crate::settings::defaults());
        let d = ChangeDecider::new(&cfg, 1);
        let (m, sd, a0) = (masses(), 0.004, 0.8);
        let a1 = a0 * 0.455 / 0.582;
        let last = segment(a0, sd, 0.0);
        let same = segment(a0 * 1.001, sd, 100.0);
        assert!(d.between_flights(&last, &same, 20.0, &m, 130.0).is_none());
        let c = d
            .between_flights(&last, &segment(a1, sd, 100.0), 20.0, &m, 130.0)
            .unwrap();
        assert_eq!((c.t_s, c.detected_t_s), (100.0, 130.0));
        let r = (a1 - a0) / a0;
        let w = a0 * a0 / (2.0 * sd * sd);
        assert!((c.stat - r * r * w).abs() < 1e-9 * c.stat, "{c:?}");
        let delta = c.delta.unwrap();
        let var = (0.455 * sd / a0).powi(2) + (0.582 * sd / a1).powi(2);
        assert!((delta.mass - 0.127).abs() < 1e-9, "{delta:?}");
        assert!((delta.var - var).abs() < 1e-9 * var, "{delta:?}");
    }

    /// GIVEN a significant change (`T` = 28 against 20) whose mass is known
    /// less precisely than the smallest step (sd 62 g against 50 g) THEN it
    /// is not reported; known to 47 g, it is.
    #[test]
    fn an_imprecise_change_is_not_reported() {
        let cfg = crate::settings::pipeline(&crate::settings::defaults());
        assert_eq!(cfg.detector.payload_step_kg, 0.05);
        let d = ChangeDecider::new(&cfg, 1);
        let (last, cur) = (segment(0.8, 0.04, 0.0), segment(0.5, 0.04, 100.0));
        let c = d.between_flights(&last, &cur, 20.0, &masses(), 130.0);
        assert!(c.is_none(), "{c:?}");
        // the same change at sd 47 g is reported
        let (last, cur) = (segment(0.8, 0.03, 0.0), segment(0.5, 0.03, 100.0));
        let c = d.between_flights(&last, &cur, 20.0, &masses(), 130.0);
        assert!(c.is_some_and(|c| c.delta.unwrap().sd() < 0.05));
    }
}
