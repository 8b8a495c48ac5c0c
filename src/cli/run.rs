//! `massest run`: the daemon. Configuration: the embedded defaults, then
//! `--config FILE` (else `/etc/massest/massest.toml` where it exists), then
//! `MASSEST__SECTION__KEY`, then the flags. SIGTERM or SIGINT ends it
//! cleanly; under systemd (NOTIFY_SOCKET set) it reports readiness and
//! feeds the watchdog.

use super::settings;
use anyhow::Context;
use massest::daemon::{self, DaemonOptions, link::LinkSpec};
use std::path::{Path, PathBuf};

/// `massest run` flags.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Configuration file (else /etc/massest/massest.toml where it exists).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The vehicle's link (overrides link.connect), e.g. udpin:127.0.0.1:14550.
    #[arg(long)]
    pub connect: Option<String>,
    /// Calibration file (overrides calibration.path).
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Rewrite this JSON status file every second.
    #[arg(long)]
    pub status_file: Option<PathBuf>,
}

/// The system-wide configuration file, used where `--config` is not given.
pub const SYSTEM_CONFIG: &str = "/etc/massest/massest.toml";

pub fn run(a: Args) -> anyhow::Result<()> {
    let file = a.config.clone().or_else(|| {
        Path::new(SYSTEM_CONFIG)
            .exists()
            .then(|| PathBuf::from(SYSTEM_CONFIG))
    });
    let mut cfg = settings::load(file.as_deref())?;
    if let Some(c) = a.connect {
        if !massest::config::valid_address(&c) {
            return Err(super::usage::UsageError(format!(
                "--connect {c}: expected udpin:, udpout:, tcpin:, tcpout:HOST:PORT or serial:DEVICE:BAUD"
            ))
            .into());
        }
        cfg.link.connect = c;
    }
    // --calibration, else calibration.path, else the service's state directory
    let calibration = a
        .calibration
        .or_else(|| {
            (!cfg.calibration.path.is_empty()).then(|| PathBuf::from(&cfg.calibration.path))
        })
        .or_else(|| {
            std::env::var_os("STATE_DIRECTORY").map(|d| PathBuf::from(d).join("calibration.json"))
        });
    let notify = std::env::var_os("NOTIFY_SOCKET").is_some();
    match &file {
        Some(f) => {
            tracing::info!(config = %f.display(), "configuration: the embedded defaults, then this file, then MASSEST__* variables")
        }
        None => tracing::info!(
            "configuration: the embedded defaults, then MASSEST__* variables (no file)"
        ),
    }
    let opts = DaemonOptions {
        link: LinkSpec::Address(cfg.link.connect.clone()),
        config: cfg,
        status_file: a.status_file,
        calibration_path: calibration,
        notify_systemd: notify,
    };
    // one thread for the links and the session loop (no cross-thread wake-up
    // per frame); the estimator has its own thread
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("starting the runtime")?;
    let report = rt.block_on(async {
        let shutdown = async {
            #[cfg(unix)]
            {
                let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
                tokio::select! {
                    _ = tokio::signal::ctrl_c() => {}
                    _ = async { match term.as_mut() { Some(t) => { t.recv().await; } None => std::future::pending().await } } => {}
                }
            }
            #[cfg(not(unix))]
            let _ = tokio::signal::ctrl_c().await;
            tracing::info!("stopping");
        };
        daemon::run(opts, shutdown).await
    })
    .map_err(|e| match e {
        // a calibration that exists but is unusable is a configuration error
        daemon::DaemonError::Calibration(_) => anyhow::Error::new(super::usage::UsageError(e.to_string())),
        other => anyhow::Error::new(other),
    })?;
    tracing::info!(
        messages = report.messages,
        samples = report.samples,
        queue_drops = report.queue_drops,
        alerts = report.alerts,
        "stopped"
    );
    Ok(())
}
