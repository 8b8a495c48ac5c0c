//! The one configuration mapped onto the library's settings, so that the
//! demo, replay, calibrate and the daemon decide alike.

use crate::calibrate::CalibrateConfig;
use crate::config::Config;
use crate::estimate::iv::IvOptions;
use crate::ingest::ReaderConfig;
use crate::mavlink::decode::DecoderConfig;
use crate::pipeline::PipelineConfig;
use crate::replay::ReplayConfig;

/// The pipeline at sample time `ts`.
pub fn pipeline(cfg: &Config, ts: f64) -> PipelineConfig {
    let mut p = PipelineConfig::new(ts);
    p.window_s = cfg.estimator.window_s;
    p.solve_every_s = cfg.estimator.solve_every_s;
    p.min_window_s = cfg.estimator.min_segment_s;
    p.max_segment_s = cfg.estimator.max_segment_s;
    p.hac_s = cfg.estimator.hac_s;
    p.false_alarms_per_hour = cfg.alerts.false_alarms_per_hour;
    p.min_relative_change = cfg.alerts.payload_step_kg / cfg.vehicle.reference_mass_kg;
    p.ekf_q_a = cfg.estimator.ekf_q_a;
    p.detector.max_mass_kg = cfg.alerts.max_mass_kg;
    p.detector.payload_step_kg = cfg.alerts.payload_step_kg;
    p.detector.confidence = cfg.alerts.confidence;
    p
}

/// Messages to samples.
pub fn reader(cfg: &Config) -> ReaderConfig {
    let i = &cfg.input;
    ReaderConfig {
        decoder: DecoderConfig {
            system_id: cfg.vehicle.system_id,
            imu: i.imu_source,
            reference: i.reference_source,
            rc_roll_channel: i.rc_roll_channel,
            rc_pitch_channel: i.rc_pitch_channel,
            rc_min_us: i.rc_min_us,
            rc_max_us: i.rc_max_us,
        },
        min_rate_hz: i.min_rate_hz,
        ..ReaderConfig::default()
    }
}

/// Replay settings (the pipeline's `ts` is measured from the log).
pub fn replay(cfg: &Config) -> ReplayConfig {
    ReplayConfig {
        reader: reader(cfg),
        pipeline: pipeline(cfg, 0.005),
    }
}

/// Calibration settings; a given `drag_exponent` overrides fitting it.
pub fn calibrate(cfg: &Config, drag_exponent: Option<f64>) -> CalibrateConfig {
    CalibrateConfig {
        reader: reader(cfg),
        iv: IvOptions::bias_robust(),
        min_segment_s: cfg.estimator.min_segment_s,
        drag_exponent,
        default_drag_exponent: cfg.estimator.drag_exponent,
        max_rel_sd: 0.1,
    }
}
