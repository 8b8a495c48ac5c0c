//! `massest run`: the tokio service on a companion computer.
//!
//! One receive task per link forwards frames to a session loop that
//! decodes and gates them (cheap) and hands flight samples to the
//! estimator thread in batches, once per decision (about once a second),
//! through a mailbox that may drop samples but never a control input
//! ([`mailbox`]); the thread runs the same [`crate::driver::Driver`] as a
//! replay. The loop also publishes:
//! HEARTBEAT at 1 Hz as an onboard controller, NAMED_VALUE_FLOAT (MASS,
//! MASS_SD, DMASS, MASS_EKF, MASS_THR) at 2 Hz, STATUSTEXT for every alert,
//! and SET_MESSAGE_INTERVAL requests at start and after a link loss (the
//! thrust channel's streams and parameters too: [`thrust_streams`]), checking
//! the COMMAND_ACK. A COMMAND_LONG MAV_CMD_USER_1 addressed to massest
//! makes the coming flight a calibration flight. Nothing is sent before the
//! vehicle has been heard (it gives the system id, and `udpin` cannot
//! answer before a first datagram).

pub mod estimator;
pub mod handover;
pub mod link;
pub mod mailbox;
pub mod publisher;
pub mod received;
mod report;
mod session;
pub mod signing;
pub mod status;
pub mod thrust_streams;
pub mod thrust_watch;
pub mod udp;
pub mod vehicle;

use crate::calibration::{Calibration, CalibrationError};
use crate::config::Config;
use crate::detect::Severity;
use crate::ingest::Ingest;
use crate::settings;
use estimator::{EstimatorSetup, NextDecision};
use link::{Link, LinkSpec};
use mailbox::Mailbox;
use publisher::Publisher;
pub use report::Report;
use session::{Ended, Session};
use signing::Signer;
use status::{Status, StatusFile};
use std::future::Future;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;
use thiserror::Error;
use tokio::sync::mpsc;
use tokio::time::Instant;

/// Why the daemon could not run.
#[derive(Debug, Error)]
pub enum DaemonError {
    /// A link could not be opened.
    #[error("link {link}: {source}")]
    Link {
        /// The link.
        link: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The calibration file exists but cannot be used: flying with a
    /// silently missing calibration is the worst case, so the daemon stops.
    #[error("calibration {0}")]
    Calibration(String),
    /// The estimator thread could not be started.
    #[error("starting the estimator thread: {0}")]
    Thread(std::io::Error),
    /// The signing key is unusable.
    #[error("signing key {path}: {reason}")]
    Signing {
        /// The key file.
        path: String,
        /// Why.
        reason: String,
    },
}

/// What the daemon needs beyond its configuration.
#[derive(Debug)]
pub struct DaemonOptions {
    /// The configuration.
    pub config: Config,
    /// The vehicle link (from `link.connect`, or a socket in tests).
    pub link: LinkSpec,
    /// The status file, rewritten every second.
    pub status_file: Option<PathBuf>,
    /// The calibration file read at start and written by calibration flights.
    pub calibration_path: Option<PathBuf>,
    /// Tell systemd about readiness and the watchdog.
    pub notify_systemd: bool,
}

/// Runs the daemon until `shutdown` resolves.
pub async fn run(
    opts: DaemonOptions,
    shutdown: impl Future<Output = ()>,
) -> Result<Report, DaemonError> {
    let cfg = opts.config.clone();
    let signer = signer(&cfg)?;
    let calibration = load_calibration(opts.calibration_path.as_deref())?;
    let mailbox = Arc::new(Mailbox::new(cfg.daemon.queue_capacity as usize));
    let next_decision = Arc::new(NextDecision::new());
    let (ev_tx, mut ev_rx) = mpsc::unbounded_channel();
    let setup = EstimatorSetup {
        driver: settings::driver(&cfg),
        calibration: calibration.clone(),
        calibration_path: opts.calibration_path.clone(),
    };
    let (m, n) = (mailbox.clone(), next_decision.clone());
    let worker = std::thread::Builder::new()
        .name("massest-estimator".into())
        .spawn(move || estimator::run(m, n, ev_tx, setup))
        .map_err(DaemonError::Thread)?;
    let mut outputs = Vec::new();
    for o in &cfg.link.outputs {
        match Link::new(LinkSpec::Address(o.clone())).open().await {
            Ok(c) => outputs.push(c),
            Err(source) => {
                return Err(DaemonError::Link {
                    link: format!("output {o}"),
                    source,
                });
            }
        }
    }
    let publisher = Publisher::new(cfg.daemon.component_id, outputs, signer, Instant::now());
    let mut session = Session::new(
        cfg.clone(),
        Ingest::new(settings::reader(&cfg)),
        handover::Handover::new(mailbox.clone(), next_decision),
        publisher,
        Status::new(calibration.is_some()),
        opts.status_file.clone().map(StatusFile::new),
        opts.notify_systemd,
    );
    if calibration.is_none() {
        // said once the vehicle is known (interface.md)
        session
            .say(Severity::Info, "massest: not calibrated".into())
            .await;
    }
    let name = link_name(&opts.link);
    session.set_link_name(name.clone());
    let mut link = Link::new(opts.link);
    tokio::pin!(shutdown);
    let mut first = true;
    loop {
        let opened = tokio::select! {
            c = link.open() => match c {
                Ok(c) => c,
                Err(source) if first => return Err(DaemonError::Link { link: name, source }),
                Err(e) => {
                    tracing::warn!("link {name}: {e}; retrying in 1 s");
                    tokio::select! {
                        _ = tokio::time::sleep(Duration::from_secs(1)) => continue,
                        _ = &mut shutdown => break,
                    }
                }
            },
            _ = &mut shutdown => break,
        };
        if first {
            tracing::info!(link = %name, "massest running");
            session.notify_systemd(sd_notify::NotifyState::Ready);
            first = false;
        }
        let ended = session.run(&opened, &mut ev_rx, &mut shutdown).await;
        if ended == Ended::Shutdown || !link.reconnects() {
            break;
        }
        tracing::warn!(link = %name, "link closed; reconnecting");
    }
    session.notify_systemd(sd_notify::NotifyState::Stopping);
    mailbox.stop();
    let _ = tokio::task::spawn_blocking(move || worker.join()).await;
    while let Ok(ev) = ev_rx.try_recv() {
        session.record_late(ev);
    }
    Ok(session.finish())
}

/// The calibration at `path`: none yet is the first boot (said, and the
/// daemon runs uncalibrated); a file that exists but does not load stops
/// the daemon.
fn load_calibration(path: Option<&std::path::Path>) -> Result<Option<Calibration>, DaemonError> {
    let Some(p) = path else {
        tracing::info!("no calibration file configured: running uncalibrated (ratios only)");
        return Ok(None);
    };
    match Calibration::load(p) {
        Ok(c) => {
            let axes: Vec<&str> = c.axes.keys().map(String::as_str).collect();
            tracing::info!(
                path = %p.display(),
                reference_mass_kg = c.reference_mass_kg,
                axes = ?axes,
                gamma = c.gamma,
                "calibration loaded"
            );
            Ok(Some(c))
        }
        Err(CalibrationError::Io { source, .. })
            if source.kind() == std::io::ErrorKind::NotFound =>
        {
            tracing::info!(
                path = %p.display(),
                "no calibration yet: running uncalibrated until a calibration flight (docs/install.md)"
            );
            Ok(None)
        }
        Err(e) => Err(DaemonError::Calibration(e.to_string())),
    }
}

fn link_name(spec: &LinkSpec) -> String {
    let local =
        |a: std::io::Result<std::net::SocketAddr>| a.map(|a| a.to_string()).unwrap_or_default();
    match spec {
        LinkSpec::Address(a) => a.clone(),
        LinkSpec::UdpIn(s) => format!("udpin:{}", local(s.local_addr())),
        LinkSpec::TcpIn(l) => format!("tcpin:{}", local(l.local_addr())),
    }
}

/// The signer from `[signing]`: the key file must hold 32 bytes and must
/// not be readable or writable by others.
fn signer(cfg: &Config) -> Result<Option<Signer>, DaemonError> {
    let s = &cfg.signing;
    if s.key_file.is_empty() {
        return Ok(None);
    }
    let bad = |reason: String| DaemonError::Signing {
        path: s.key_file.clone(),
        reason,
    };
    let meta = std::fs::metadata(&s.key_file).map_err(|e| bad(e.to_string()))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        if meta.permissions().mode() & 0o007 != 0 {
            return Err(bad("readable or writable by others: chmod 600 it".into()));
        }
    }
    #[cfg(not(unix))]
    let _ = meta;
    let bytes = std::fs::read(&s.key_file).map_err(|e| bad(e.to_string()))?;
    let key: [u8; 32] = bytes
        .as_slice()
        .try_into()
        .map_err(|_| bad(format!("{} bytes, a key has 32", bytes.len())))?;
    Ok(Some(Signer::new(key, s.link_id, s.require_signed)))
}
