//! The parts of the estimation pipeline (`crate::pipeline`), one job each:
//!
//! - [`change_decider`]: whether the mass changed, inside the flight or
//!   between two flights, and which data LAND NOW is decided on; every
//!   statistic with its equation;
//! - [`mass_map`]: ratios to masses through the calibrated drag laws, the
//!   fusion over axes and a change's variance;
//! - [`thrust_decider`]: the thrust channel's steps read as a payload or
//!   a loss of thrust, and the mass after a payload;
//! - [`history`]: the segments and changes flown so far, and the span
//!   since take-off or the last change;
//! - [`pooled_segments`]: a span's segments pooled into its ratio, with
//!   their scatter allowed for;
//! - [`record`]: the records they pass around (segments, changes, a
//!   decision's output) and [`pipeline_config`]: the settings.
//!
//! None of them imports the pipeline; the pipeline re-exports the records
//! and the settings, so `crate::pipeline::Segment` and the like still name
//! them. Pure, like the estimators below them.

pub mod change_decider;
pub mod history;
pub mod mass_map;
pub mod pipeline_config;
pub mod pooled_segments;
pub mod record;
pub mod thrust_decider;
