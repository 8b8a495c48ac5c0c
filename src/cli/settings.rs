//! Loading the configuration at the command line's edge.

use super::usage::UsageError;
use massest::config::Config;
pub use massest::settings::{calibrate, replay};
use std::path::Path;

/// Embedded defaults, then `file`, then the environment; a bad value is a usage error (exit 2).
pub fn load(file: Option<&Path>) -> anyhow::Result<Config> {
    Config::load(file).map_err(|e| UsageError(e.to_string()).into())
}
