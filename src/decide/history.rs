//! What the pipeline remembers of the flying: the closed segments, the
//! current one, the last flight's last segment until this flight's is
//! compared with it, the changes decided, every method on the flight
//! that ended (what a summary reports between flights), and where the
//! current span starts: the segments since take-off or since the last
//! decided change, pooled into the published ratio
//! ([`super::pooled_segments`]).
//!
//! Span boundaries: a decided change (inside the flight, between flights,
//! the thrust channel's) and the end of a flight (a disarm,
//! [`History::end_span`]). A segment that ends for another reason (a
//! flight mode under `auto`, a new IMU rate, a gap, a reported landing
//! while armed) stays in the span. A second, longer span runs from the
//! last decided change only, across flights: the same vehicle and mass
//! over the whole log where no change was found.

use super::mass_map::MassMap;
use super::pooled_segments::{Pooled, pool_axes};
use super::record::{Change, Segment};
use crate::drag_law::MassEstimate;
use crate::estimate::method_estimates::MethodEstimates;

/// Segments and changes, oldest first.
#[derive(Debug, Clone, Default)]
pub struct History {
    /// Closed segments, oldest first.
    segments: Vec<Segment>,
    /// The current segment as last solved.
    current: Option<Segment>,
    /// The last flight's last segment, until this flight's is compared with it.
    compare_with: Option<Segment>,
    changes: Vec<Change>,
    /// Every method on the last segment of the last flight that ended.
    ended_flight: Option<MethodEstimates>,
    /// The first of `segments` in the span since take-off or the last change.
    span_start: usize,
    /// The first of `segments` since the last change (across flights).
    changes_start: usize,
    /// The flight ended: the next segment starts a span.
    span_pending: bool,
}

impl History {
    /// The current segment, if any.
    pub fn current(&self) -> Option<&Segment> {
        self.current.as_ref()
    }

    /// The current segment as solved now.
    pub fn set_current(&mut self, segment: Segment) {
        if std::mem::take(&mut self.span_pending) && self.current.is_none() {
            self.span_start = self.segments.len();
        }
        self.current = Some(segment);
    }

    /// The flight is over (a disarm): the next segment starts a span; the
    /// one that ended is still what [`History::pooled`] gives till then.
    pub fn end_span(&mut self) {
        self.span_pending = true;
    }

    /// The flight ended (a gap or a landing): the current segment closes,
    /// and, if it estimated anything, the next flight is compared with it;
    /// `methods` gives what the summary reports of it from then on.
    pub fn end_flight(&mut self, methods: impl FnOnce(&Segment) -> MethodEstimates) {
        let Some(seg) = self.current.take() else {
            return;
        };
        self.ended_flight = Some(methods(&seg));
        if seg.has_estimate() {
            self.compare_with = Some(seg.clone());
        }
        self.segments.push(seg);
    }

    /// A change inside the flight closed `segment`: the flight's first
    /// segment is no longer the one to compare with the last flight.
    pub fn split(&mut self, segment: Segment) {
        self.segments.push(segment);
        self.compare_with = None;
        self.start_spans();
    }

    /// A change: the current segment (or the next) starts both spans.
    fn start_spans(&mut self) {
        self.span_start = self.segments.len();
        self.changes_start = self.span_start;
        self.span_pending = false;
    }

    /// The last flight's last segment and this flight's current one, while
    /// they are still to be compared.
    pub fn to_compare(&self) -> Option<(&Segment, &Segment)> {
        self.compare_with.as_ref().zip(self.current.as_ref())
    }

    /// The two flights were found different: compared once, reported once.
    pub fn compared(&mut self) {
        self.compare_with = None;
    }

    /// A change decided.
    pub fn record(&mut self, change: Change) {
        self.changes.push(change);
        self.start_spans();
    }

    /// Takes over what `old` flew (closed segments, changes, the flight to
    /// compare with, the ended flight's methods); the current segment
    /// stays this one's.
    pub fn continue_from(&mut self, old: History) {
        *self = History {
            current: self.current.take(),
            ..old
        };
    }

    /// Per axis, the ratio pooled over the span since take-off or the
    /// last change ([`super::pooled_segments`]).
    pub fn pooled(&self, axes: usize) -> Vec<Option<Pooled>> {
        self.pool_from(self.span_start, axes)
    }

    /// The same over every segment since the last change, across flights.
    pub fn pooled_since_change(&self, axes: usize) -> Vec<Option<Pooled>> {
        self.pool_from(self.changes_start, axes)
    }

    fn pool_from(&self, first: usize, axes: usize) -> Vec<Option<Pooled>> {
        let span = self.segments.get(first..).unwrap_or_default();
        pool_axes(axes, span.iter().chain(&self.current).map(|s| &s.ratio[..]))
    }

    /// The mass of the span: `segment`, the current segment's own, where
    /// the pool is that segment's ratios (one segment: exactly as before
    /// pooling), else the pooled ratios through the drag laws.
    pub fn span_mass(
        &self,
        masses: &MassMap,
        segment: Option<MassEstimate>,
    ) -> Option<MassEstimate> {
        let axes = self.current.as_ref().map_or(0, |c| c.ratio.len());
        let pooled = self.pooled(axes);
        let own = self.current.as_ref().is_some_and(|c| {
            pooled.iter().zip(&c.ratio).all(|(p, r)| {
                p.map(|p| p.ratio) == r.filter(|r| crate::model::is_ratio_estimate(r.mean))
            })
        });
        if own {
            return segment;
        }
        masses.fused_gaussians(
            &pooled
                .iter()
                .map(|p| p.map(|p| p.ratio))
                .collect::<Vec<_>>(),
        )
    }

    /// Every method on the flight that ended last, if any.
    pub fn ended_flight(&self) -> Option<&MethodEstimates> {
        self.ended_flight.as_ref()
    }

    /// Closed segments and the current one, oldest first.
    pub fn segments(&self) -> Vec<Segment> {
        self.segments.iter().chain(&self.current).cloned().collect()
    }

    /// Every change decided so far.
    pub fn changes(&self) -> &[Change] {
        &self.changes
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimate::fuse::Gaussian;

    fn segment(t: f64, a: f64) -> Segment {
        Segment {
            t_start_s: t,
            t_end_s: t + 10.0,
            mass: None,
            ratio: vec![Some(Gaussian::new(a, 0.01))],
        }
    }

    fn change(t_s: f64) -> Change {
        Change {
            t_s,
            detected_t_s: t_s,
            delta: None,
            mass_after_kg: None,
            rel_change: Gaussian::new(0.1, 0.01),
            stat: 30.0,
            channel: super::super::record::Channel::Drag,
        }
    }

    fn pooled_n(h: &History) -> (usize, usize) {
        let n = |p: Vec<Option<Pooled>>| p[0].map_or(0, |p| p.segments);
        (n(h.pooled(1)), n(h.pooled_since_change(1)))
    }

    /// GIVEN a segment that ends without a change (a flight mode, a gap)
    /// THEN the next pools with it; GIVEN a landing or a disarm THEN the
    /// next flight's span starts afresh, the span since the change does
    /// not; GIVEN a decided change THEN both start at the segment after it.
    #[test]
    fn spans_end_at_a_flight_end_and_at_a_change_not_at_a_split() {
        let mut h = History::default();
        h.set_current(segment(0.0, 0.3));
        h.end_flight(|_| MethodEstimates::new());
        h.set_current(segment(10.0, 0.32));
        assert_eq!(pooled_n(&h), (2, 2));
        let p = h.pooled(1)[0].unwrap();
        assert!(
            (p.ratio.mean - 0.31).abs() < 1e-12 && (p.ratio.sd() - 0.1 / 2f64.sqrt()).abs() < 1e-12
        );
        h.end_flight(|_| MethodEstimates::new());
        h.end_span();
        // between flights: the flight that ended is still the span
        assert_eq!(pooled_n(&h), (2, 2));
        h.set_current(segment(30.0, 0.31));
        assert_eq!(pooled_n(&h), (1, 3));
        h.split(segment(30.0, 0.31));
        h.set_current(segment(40.0, 0.5));
        h.record(change(40.0));
        assert_eq!(pooled_n(&h), (1, 1));
        assert_eq!(h.pooled(1)[0].unwrap().ratio.mean, 0.5);
    }
}
