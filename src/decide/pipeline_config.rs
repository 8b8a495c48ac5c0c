//! The pipeline's settings, in a leaf of their own so that the pipeline's
//! parts ([`super::change_decider`]) can read them without importing the
//! pipeline; `crate::pipeline` re-exports them.

use crate::detect::DetectorConfig;
use crate::error::{EstimateError, Result};
use crate::estimate::iv::IvOptions;
use crate::estimate::segments::SegmentConfig;
use crate::estimate::thrust::ThrustConfig;

/// Pipeline settings.
#[derive(Debug, Clone, PartialEq)]
pub struct PipelineConfig {
    /// How far back the change scan looks for a change time, s.
    pub window_s: f64,
    /// Shortest first segment of a flight that is published, s.
    pub min_window_s: f64,
    /// Block length and decision period, s.
    pub solve_every_s: f64,
    /// Longest stretch of data one estimate uses, s.
    pub max_segment_s: f64,
    /// Correlation time between blocks allowed for in the stated sd, s.
    pub hac_s: f64,
    /// Refits of a segment's instrument model (at `min_window_s` x 1, 2,
    /// 4, ...).
    pub instrument_refits: usize,
    /// Payload warnings per flight hour allowed on an unchanged vehicle.
    pub false_alarms_per_hour: f64,
    /// Smallest relative change of the ratio that splits a segment when
    /// no drag law gives masses.
    pub min_relative_change: f64,
    /// IV options (basis and prefilter clip of the segment IV).
    pub iv: IvOptions,
    /// Per-sample random walk variance of the EKF's ratio (tracking; the
    /// paper's 1.25e-10 would take minutes to follow a payload).
    pub ekf_q_a: f64,
    /// Decisions.
    pub detector: DetectorConfig,
    /// The thrust channel, where the samples carry the vertical channel
    /// (its false-alarm rate is set by [`Self::with_thrust_channel`]).
    pub thrust: ThrustConfig,
    /// Whether the thrust channel runs where the samples carry it.
    pub thrust_enabled: bool,
}

impl PipelineConfig {
    /// A sample time `ts` the settings can run at: positive and finite, and
    /// a window that holds the first segment.
    pub fn check_timing(&self, ts: f64) -> Result<()> {
        if ts > 0.0 && ts.is_finite() && self.window_s >= self.min_window_s {
            return Ok(());
        }
        Err(EstimateError::InvalidArgument(format!(
            "sample time {ts} s, window {} s, first segment {} s",
            self.window_s, self.min_window_s
        )))
    }

    /// The settings with the thrust channel beside the drag channel: the
    /// configured false-alarm rate shared by the two change tests, half
    /// each (`alerts.false_alarms_per_hour` covers both together).
    pub fn with_thrust_channel(&self) -> Self {
        let rate = self.false_alarms_per_hour / 2.0;
        Self {
            false_alarms_per_hour: rate,
            thrust: ThrustConfig {
                false_alarms_per_hour: rate,
                ..self.thrust
            },
            ..self.clone()
        }
    }

    /// The segment estimator's settings at sample time `ts`.
    pub fn segments(&self, ts: f64) -> SegmentConfig {
        SegmentConfig {
            ts,
            block_s: self.solve_every_s,
            window_s: self.window_s,
            min_segment_s: self.min_window_s,
            max_segment_s: self.max_segment_s,
            hac_s: self.hac_s,
            instrument_refits: self.instrument_refits,
            false_alarms_per_hour: self.false_alarms_per_hour,
            basis_time_constants_s: self.iv.basis_time_constants_s.clone(),
            clip_tau_s: self.iv.prefilter.clip_tau_s(),
        }
    }
}
