//! What [`crate::daemon::run`] returns: its counters at the end. A leaf,
//! so that the session that counts and the service that returns them do
//! not import each other.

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
