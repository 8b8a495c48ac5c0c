//! The one configuration mapped onto the library's settings, so that the
//! demo, replay, calibrate and the daemon decide alike. Every number here
//! comes from a [`Config`] (the embedded `config/massest.toml` or what
//! overrides it); [`defaults`] is the embedded one, for tests and tools.

use crate::calibrate::CalibrateConfig;
use crate::config::Config;
use crate::detect::DetectorConfig;
use crate::driver::DriverConfig;
use crate::estimate::iv::IvOptions;
use crate::estimate::thrust::ThrustConfig;
use crate::gate::GateConfig;
use crate::ingest::ReaderConfig;
use crate::mavlink::decode::DecoderConfig;
use crate::pipeline::PipelineConfig;
use crate::replay::ReplayConfig;

/// The embedded configuration.
pub fn defaults() -> Config {
    Config::embedded()
}

/// The decisions.
pub fn detector(cfg: &Config) -> DetectorConfig {
    let a = &cfg.alerts;
    DetectorConfig {
        max_mass_kg: a.max_mass_kg,
        payload_step_kg: a.payload_step_kg,
        confidence: a.confidence,
        hold: a.land_hold_solves,
        repeat_s: a.land_repeat_s,
        max_rel_sd: a.land_max_rel_sd,
    }
}

/// The pipeline (its sample time is measured, not configured).
pub fn pipeline(cfg: &Config) -> PipelineConfig {
    let e = &cfg.estimator;
    PipelineConfig {
        window_s: e.window_s,
        min_window_s: e.min_segment_s,
        solve_every_s: e.solve_every_s,
        max_segment_s: e.max_segment_s,
        hac_s: e.hac_s,
        instrument_refits: e.instrument_refits as usize,
        false_alarms_per_hour: cfg.alerts.false_alarms_per_hour,
        // without a calibration there are no masses: the step relative to
        // the reference mass is the smallest change of the ratio reported
        min_relative_change: cfg.alerts.payload_step_kg / cfg.vehicle.reference_mass_kg,
        iv: IvOptions::bias_robust(),
        ekf_q_a: e.ekf_q_a,
        detector: detector(cfg),
        thrust: ThrustConfig::default(),
        thrust_enabled: e.thrust_channel,
    }
}

/// Messages to samples.
pub fn reader(cfg: &Config) -> ReaderConfig {
    let i = &cfg.input;
    ReaderConfig {
        decoder: DecoderConfig {
            system_id: cfg.vehicle.system_id,
            imu: i.imu_source,
            imu_instance: i.imu_instance,
            reference: i.reference_source,
            rc_roll_channel: i.rc_roll_channel,
            rc_pitch_channel: i.rc_pitch_channel,
            rc_min_us: i.rc_min_us,
            rc_max_us: i.rc_max_us,
        },
        gate: GateConfig {
            gap_periods: i.gap_periods,
            restart_s: i.restart_s,
            bias_min_samples: i.bias_min_samples,
            rate_window: i.rate_window as usize,
        },
        min_rate_hz: i.min_rate_hz,
        max_rate_hz: i.max_rate_hz,
        range: None,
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
        max_rel_sd: cfg.calibration.max_rel_sd,
    }
}

/// The estimator driver.
pub fn driver(cfg: &Config) -> DriverConfig {
    DriverConfig {
        pipeline: pipeline(cfg),
        calibrate: calibrate(cfg, None),
    }
}

/// Replay settings.
pub fn replay(cfg: &Config) -> ReplayConfig {
    ReplayConfig {
        reader: reader(cfg),
        driver: driver(cfg),
    }
}
