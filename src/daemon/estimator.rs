//! The estimator thread: the [`Driver`] fed from the mailbox, its events
//! out to the session, calibrations saved. It wakes once per batch (the
//! session hands samples over once per decision, about once a second) and
//! for control inputs, so the receive loop never waits on estimation.

use super::mailbox::{Mailbox, Work};
use crate::calibration::Calibration;
use crate::detect::Severity;
use crate::driver::{Driver, DriverConfig, Event};
use crate::pipeline::Output;
use crate::sample::Input;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use tokio::sync::mpsc::UnboundedSender;

/// What the estimator tells the session.
#[derive(Debug, Clone)]
pub enum EstimatorEvent {
    /// A re-solve, and when the sample that closed its block arrived.
    Output(Box<Output>, Instant),
    /// A status text to publish.
    Text(Severity, String),
}

/// The estimator's settings.
#[derive(Debug, Clone)]
pub struct EstimatorSetup {
    /// The driver.
    pub driver: DriverConfig,
    /// The calibration in use at start.
    pub calibration: Option<Calibration>,
    /// Where calibration flights are saved.
    pub calibration_path: Option<PathBuf>,
}

/// The sensor time of the next decision, shared with the session so that
/// it hands the samples over when a block is due (NaN: at once).
#[derive(Debug)]
pub struct NextDecision(AtomicU64);

impl NextDecision {
    /// Unknown yet: hand over at once.
    pub fn new() -> Self {
        Self(AtomicU64::new(f64::NAN.to_bits()))
    }

    /// The time, s (None: unknown).
    pub fn get(&self) -> Option<f64> {
        Some(f64::from_bits(self.0.load(Ordering::Acquire))).filter(|t| t.is_finite())
    }

    fn set(&self, t: Option<f64>) {
        self.0
            .store(t.unwrap_or(f64::NAN).to_bits(), Ordering::Release);
    }
}

impl Default for NextDecision {
    fn default() -> Self {
        Self::new()
    }
}

/// Runs until [`Work::Stop`].
pub fn run(
    mailbox: Arc<Mailbox>,
    next: Arc<NextDecision>,
    events: UnboundedSender<EstimatorEvent>,
    setup: EstimatorSetup,
) {
    let mut driver = Driver::new(setup.driver.clone(), setup.calibration.as_ref());
    let block_s = setup.driver.pipeline.thrust.block_s;
    let send = |e: EstimatorEvent| {
        let _ = events.send(e);
    };
    let mut last_s = None;
    loop {
        let Some(work) = mailbox.pop(Duration::from_secs(5)) else {
            continue;
        };
        match work {
            Work::Stop => break,
            Work::Samples(batch) => {
                for (s, arrived) in batch {
                    last_s = Some(s.sensor_s);
                    for ev in driver.feed(Input::Sample(s)) {
                        handle(ev, arrived, &setup, &send);
                    }
                }
            }
            Work::Control(control) => {
                for ev in driver.feed(Input::Control(control)) {
                    handle(ev, Instant::now(), &setup, &send);
                }
            }
        }
        next.set(next_decision_s(&driver, block_s, last_s));
    }
}

/// The sensor time of the next decision of either channel: the drag
/// tracker's block end, or, where the pipeline runs the thrust channel,
/// the end of its block after the last sample `last_s` if sooner. Its
/// blocks lie on a grid of `block_s` (a sample at `t` is in block
/// `floor(t / block_s)`), so the block closes at the first sample at or
/// after `(floor(last_s / block_s) + 1) block_s`. Without this the thrust
/// channel's decisions (every 0.5 s) waited for the drag channel's (about
/// every second) before they were handed over: alerts up to 1 s late.
fn next_decision_s(driver: &Driver, block_s: f64, last_s: Option<f64>) -> Option<f64> {
    let drag = driver.next_decision_s()?;
    let thrust = driver
        .pipeline()
        .and_then(|p| p.thrust())
        .and(last_s)
        .map(|t| ((t / block_s).floor() + 1.0) * block_s);
    Some(thrust.map_or(drag, |t| t.min(drag)))
}

fn handle(ev: Event, arrived: Instant, setup: &EstimatorSetup, send: &impl Fn(EstimatorEvent)) {
    match ev {
        Event::Output(out) => send(EstimatorEvent::Output(out, arrived)),
        Event::Text(sev, text) => send(EstimatorEvent::Text(sev, text)),
        Event::Calibrated(cal) => {
            let Some(path) = &setup.calibration_path else {
                return;
            };
            match cal.save(path) {
                Ok(()) => tracing::info!(path = %path.display(), "calibration saved"),
                Err(e) => {
                    tracing::warn!("calibration kept in memory, not saved: {e}");
                    send(EstimatorEvent::Text(
                        Severity::Warning,
                        "Calibration not saved: see the log".into(),
                    ));
                }
            }
        }
    }
}
