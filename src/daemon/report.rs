//! What [`crate::daemon::run`] returns: its counters at the end, read off
//! the status file's counters (one count of each thing, kept by the
//! session in [`Status`]). Its own file, so that the session that counts
//! and the service that returns them do not import each other.

use super::status::Status;

/// Counters at the end.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Report {
    /// Frames received.
    pub messages: u64,
    /// Flight samples handed to the estimator.
    pub samples: u64,
    /// Samples the queue dropped.
    pub queue_drops: u64,
    /// Alerts published.
    pub alerts: u64,
}

impl Report {
    /// The counters of `status`.
    pub fn of(status: &Status) -> Self {
        Self {
            messages: status.messages.read,
            samples: status.samples.used,
            queue_drops: status.samples.queue_drops.unwrap_or(0),
            alerts: status.alerts,
        }
    }
}
