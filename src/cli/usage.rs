//! What the commands share from the command line: the usage error (exit
//! status 2) and the axes flag. Its own file, so that the commands and the
//! dispatch that runs them do not import each other.

use clap::ValueEnum;

/// A bad flag or value: exit status 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// Which axes to fly and estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Axes {
    /// The roll axis only, as in the paper.
    Roll,
    /// Roll and pitch, fused by their variances.
    Both,
}
