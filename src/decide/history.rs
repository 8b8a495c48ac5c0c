//! What the pipeline remembers of the flying: the closed segments, the
//! current one, the last flight's last segment until this flight's is
//! compared with it, the changes decided, and every method on the flight
//! that ended (what a summary reports between flights).

use super::record::{Change, Segment};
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
}

impl History {
    /// The current segment, if any.
    pub fn current(&self) -> Option<&Segment> {
        self.current.as_ref()
    }

    /// The current segment as solved now.
    pub fn set_current(&mut self, segment: Segment) {
        self.current = Some(segment);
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
    }

    /// Takes over what `old` flew (closed segments, changes, the flight to
    /// compare with, the ended flight's methods); the current segment
    /// stays this one's.
    pub fn continue_from(&mut self, old: History) {
        self.segments = old.segments;
        self.changes = old.changes;
        self.compare_with = old.compare_with;
        self.ended_flight = old.ended_flight;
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
