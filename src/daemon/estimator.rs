//! The estimator thread: the pipeline per sample, calibration flights,
//! events out. It owns everything slow, so that the receive loop never
//! waits on estimation.

use super::queue::DropOldest;
use crate::calibrate::{CalibrateConfig, calibrate_captured};
use crate::calibration::Calibration;
use crate::detect::Severity;
use crate::ingest::FlightSample;
use crate::pipeline::{Output, Pipeline, PipelineConfig};
use crate::sample::AxisSeries;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::mpsc::UnboundedSender;

/// Work for the estimator.
#[derive(Debug, Clone)]
pub enum Work {
    /// A gated flight sample and when it arrived.
    Sample(FlightSample, Instant),
    /// The vehicle disarmed: a flight ended.
    Disarmed,
    /// A calibration flight at this mass is coming (None cancels).
    Calibrate(Option<f64>),
    /// Stop the thread.
    Stop,
}

/// What the estimator tells the daemon.
#[derive(Debug, Clone)]
pub enum EstimatorEvent {
    /// A re-solve, and when the sample that triggered it arrived.
    Output(Box<Output>, Instant),
    /// A status text to publish.
    Text(Severity, String),
}

/// The estimator's settings.
#[derive(Debug, Clone)]
pub struct EstimatorSetup {
    /// The pipeline (its `ts` is measured).
    pub pipeline: PipelineConfig,
    /// Calibration flights.
    pub calibrate: CalibrateConfig,
    /// The calibration in use at start.
    pub calibration: Option<Calibration>,
    /// Where calibration flights are saved.
    pub calibration_path: Option<PathBuf>,
}

struct Capture {
    mass: f64,
    segments: Vec<[AxisSeries; 2]>,
    period: f64,
}

/// Runs until [`Work::Stop`].
pub fn run(
    queue: Arc<DropOldest<Work>>,
    events: UnboundedSender<EstimatorEvent>,
    setup: EstimatorSetup,
) {
    let mut laws = setup.calibration.as_ref().map(|c| c.laws());
    let mut pipeline: Option<Pipeline> = None;
    let mut capture: Option<Capture> = None;
    let say = |sev: Severity, text: String| {
        let _ = events.send(EstimatorEvent::Text(sev, text));
    };
    loop {
        let Some(work) = queue.pop(Duration::from_millis(200)) else {
            continue;
        };
        match work {
            Work::Stop => break,
            Work::Sample(s, arrived) => {
                if let Some(c) = capture.as_mut() {
                    if s.new_segment || c.segments.is_empty() {
                        c.segments.push(Default::default());
                    }
                    if let Some(seg) = c.segments.last_mut() {
                        for (series, a) in seg.iter_mut().zip(&s.axes) {
                            series.gyro.push(a.gyro);
                            series.accel.push(a.accel);
                            series.reference.push(a.reference);
                        }
                    }
                    c.period = s.period_s;
                }
                if pipeline.is_none() {
                    let mut pc = setup.pipeline.clone();
                    pc.ts = s.period_s;
                    let axes = laws.as_ref().map_or(2, |l| l.len());
                    match Pipeline::new(pc, axes, laws.clone()) {
                        Ok(p) => pipeline = Some(p),
                        Err(e) => {
                            tracing::error!("pipeline: {e}");
                            continue;
                        }
                    }
                }
                let Some(p) = pipeline.as_mut() else { continue };
                if s.new_segment {
                    p.break_segment();
                }
                let n = laws.as_ref().map_or(2, |l| l.len());
                if let Some(out) = p.push(s.sensor_s, &s.axes[..n]) {
                    let _ = events.send(EstimatorEvent::Output(Box::new(out), arrived));
                }
            }
            Work::Disarmed => {
                if let Some(p) = pipeline.as_mut() {
                    p.break_segment();
                }
                if let Some(c) = capture.take() {
                    match finish_calibration(&c, &setup) {
                        Ok((cal, saved)) => {
                            let roll = &cal.axes["roll"];
                            say(
                                Severity::Info,
                                format!(
                                    "Calibrated: lambda {:.3} N s/m at {:.3} kg",
                                    roll.lambda_ns_m, c.mass
                                ),
                            );
                            if let Err(e) = saved {
                                tracing::warn!("calibration kept in memory, not saved: {e}");
                                say(
                                    Severity::Warning,
                                    "Calibration not saved: see the log".into(),
                                );
                            }
                            laws = Some(cal.laws());
                            pipeline = None;
                        }
                        Err(e) => {
                            tracing::warn!("calibration flight failed: {e}");
                            say(Severity::Warning, format!("Calibration failed: {e}"));
                        }
                    }
                }
            }
            Work::Calibrate(Some(kg)) => {
                capture = Some(Capture {
                    mass: kg,
                    segments: Vec::new(),
                    period: setup.pipeline.ts,
                });
                say(
                    Severity::Info,
                    format!("Calibration flight at {kg:.3} kg: fly it"),
                );
            }
            Work::Calibrate(None) => {
                if capture.take().is_some() {
                    say(Severity::Info, "Calibration flight cancelled".into());
                }
            }
        }
    }
}

/// The calibration from a captured flight, and whether saving it worked.
fn finish_calibration(
    c: &Capture,
    setup: &EstimatorSetup,
) -> Result<(Calibration, Result<(), String>), String> {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let cal = calibrate_captured(
        "calibration flight",
        c.mass,
        &c.segments,
        c.period,
        &setup.calibrate,
        now,
    )
    .map_err(|e| e.to_string())?;
    let saved = match &setup.calibration_path {
        Some(p) => cal.save(p).map_err(|e| e.to_string()),
        None => Ok(()),
    };
    Ok((cal, saved))
}
