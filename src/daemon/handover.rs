//! The session's side of the estimator thread: flight samples kept in a
//! batch and handed over once per decision, control inputs after the
//! samples before them. The estimator says when its next block closes
//! ([`NextDecision`]); the batch goes when the sample due to close it is
//! in, so the thread wakes about once a second and an alert is not late.

use super::estimator::NextDecision;
use super::mailbox::{Mailbox, Timed};
use crate::sample::{Control, FlightSample};
use std::sync::Arc;
use std::time::Duration;
use tokio::time::Instant;

/// Samples wait at most this long for their decision before they are
/// handed over anyway (a stalled or slow IMU stream).
const MAX_BATCH_AGE: Duration = Duration::from_millis(1500);

/// The batch and where it goes.
pub struct Handover {
    mailbox: Arc<Mailbox>,
    next: Arc<NextDecision>,
    batch: Vec<Timed>,
    since: Option<Instant>,
    /// Sensor time of the last sample handed over.
    handed_s: f64,
}

impl Handover {
    /// Hands over to `mailbox` on the schedule `next`.
    pub fn new(mailbox: Arc<Mailbox>, next: Arc<NextDecision>) -> Self {
        Self {
            mailbox,
            next,
            batch: Vec::new(),
            since: None,
            handed_s: f64::NEG_INFINITY,
        }
    }

    /// One gated sample (with the filled ones before it) read at `now`.
    pub fn sample(&mut self, s: &FlightSample, now: Instant) {
        let due = self.next.get();
        self.batch
            .extend(s.with_fill().map(|s| (s, now.into_std())));
        self.since.get_or_insert(now);
        // the sample due to close the block is in (half a period early,
        // for jitter); at once before the estimator knows its schedule,
        // and at once when the sensor clock went back (an autopilot
        // rebooted between flights): the schedule is of the old clock, and
        // waiting for it would hold the batch until it is stale
        let restarted = s.sensor_s < self.handed_s;
        let closes = restarted
            || match due {
                Some(t) if t > self.handed_s => s.sensor_s >= t - 0.5 * s.period_s,
                Some(_) => false,
                None => true,
            };
        if closes {
            self.flush();
        }
    }

    /// A control input, after the samples before it (order is kept).
    pub fn control(&mut self, control: Control) {
        self.flush();
        self.mailbox.push_control(control);
    }

    /// The batch to the estimator now.
    pub fn flush(&mut self) {
        if let Some((s, _)) = self.batch.last() {
            self.handed_s = s.sensor_s;
        }
        self.since = None;
        self.mailbox.push_samples(std::mem::take(&mut self.batch));
    }

    /// Hands over a batch that has waited too long.
    pub fn flush_if_stale(&mut self, now: Instant) {
        if self.since.is_some_and(|t| now - t > MAX_BATCH_AGE) {
            self.flush();
        }
    }

    /// Samples the mailbox dropped.
    pub fn dropped(&self) -> u64 {
        self.mailbox.dropped()
    }
}
