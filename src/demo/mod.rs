//! `massest demo`, the embedded default, as library code: the daemon on
//! loopback UDP with the given configuration, and a simulated vehicle
//! (real MAVLink frames of the paper scenario) that a ground station tells
//! with MAV_CMD_USER_1 that its first flight is a calibration flight at
//! the reference mass; it flies it, then flies 60 s picking up 127 g at
//! 25 s. What the daemon publishes comes out as a ground station shows it,
//! one line at a time through `print`.
//!
//! The simulated vehicle streams the thrust channel's messages as an
//! ArduCopter does (whatever the daemon's configuration), and the demo
//! runs the daemon with `estimator.thrust_channel` on, unless
//! [`DemoOptions::thrust`] is false: its vehicle's motors follow the model
//! the channel assumes. On real vehicles the default stays off
//! (docs/thrust.md), and the demo says so.

pub mod autopilot;
pub mod ground_station;
pub mod vehicle;

use crate::config::Config;
use crate::daemon::link::{Conn, LinkSpec};
use crate::daemon::{self, DaemonError, DaemonOptions, Report};
use crate::mavlink::dialect::MavMessage;
use crate::mavlink::flight_log::{LogOptions, heartbeat};
use crate::sim::{PayloadStep, Scenario};
use ground_station::{Seen, Station};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;
use thiserror::Error;
use tokio::sync::watch;
use vehicle::{GCS, Sender, VEHICLE, autopilot, calibration_command, fly, with_thrust_channel};

/// The payload the second flight picks up.
pub const PAYLOAD: PayloadStep = PayloadStep {
    at_s: 25.0,
    kg: 0.127,
};
/// What the columns of the ground station's lines mean, said once.
const EXPLAIN: &str =
    "  time: s since take-off (of flight time: the vehicle flies faster than real time)
  MASS      the mass estimate, kg: over all data since take-off or since the last payload change
  MASS_SD   its standard deviation, kg
  DMASS     MASS minus the calibrated mass, kg (positive: heavier than calibrated)
  MASS_EKF  the EKF's running estimate, kg (follows a change gradually)
  After a pick-up MASS stays on the old mass until the change is decided (about 10 s: the
  change test waits for enough evidence), then moves at once to the new one; MASS_EKF drifts
  towards it meanwhile.";
/// The columns and texts of the thrust channel, said once when it is on.
const EXPLAIN_THRUST: &str =
    "  MASS_THR  the thrust channel's mass, kg, once it decided a payload: the mass before it
            times the step in motor command per vertical specific force
  With the thrust channel a pick-up is seen within a second or two; the text after a
  change says which channel decided it.";
/// What the demo says when it runs the daemon with the thrust channel off.
const THRUST_OFF: &str = "thrust channel: off (--no-thrust; as on a real vehicle by default): \
     the drag channel decides alone; the vehicle still streams its motor outputs";
/// What the demo says when it runs the daemon with the thrust channel on.
const THRUST_ON: &str = "thrust channel: on for this simulated vehicle (estimator.thrust_channel = true: \
     motor outputs at 25 Hz against the vertical specific force);\n  off by default on real \
     vehicles (docs/thrust.md); --no-thrust shows the drag channel alone";

/// Time on the ground before each take-off, s.
const GROUND_S: f64 = 5.0;
/// The longest the demo waits for an answer of the daemon, s of wall time.
const ANSWER_S: u64 = 30;

/// Why the demo could not run.
#[derive(Debug, Error)]
pub enum DemoError {
    /// A socket or directory.
    #[error("{what}: {source}")]
    Io {
        /// What was being done.
        what: &'static str,
        /// The cause.
        source: std::io::Error,
    },
    /// The daemon stopped with an error.
    #[error("the daemon: {0}")]
    Daemon(#[from] DaemonError),
    /// The daemon did not answer in time.
    #[error("waiting for {0}: no answer within {ANSWER_S} s")]
    Timeout(&'static str),
}

fn io(what: &'static str) -> impl FnOnce(std::io::Error) -> DemoError {
    move |source| DemoError::Io { what, source }
}

/// The demo's settings.
#[derive(Clone)]
pub struct DemoOptions {
    /// Speed-up of the simulated vehicle over real time.
    pub speed: f64,
    /// Seed of the simulated flights.
    pub seed: u64,
    /// Run the daemon with the thrust channel on.
    pub thrust: bool,
    /// Where the lines go.
    pub print: Arc<dyn Fn(String) + Send + Sync>,
}

/// What the demo saw at the end.
#[derive(Debug, Clone)]
pub struct DemoReport {
    /// The daemon's counters.
    pub daemon: Report,
    /// Alerts the ground station received.
    pub alerts: u64,
}

/// Runs the demo to the end of the second flight.
pub async fn run(mut cfg: Config, opts: DemoOptions) -> Result<DemoReport, DemoError> {
    let print = opts.print.clone();
    // the vehicle flies faster than real time: the UDP link is read as
    // often in flight time as a real one is
    cfg.daemon.udp_drain_ms = ((cfg.daemon.udp_drain_ms as f64 / opts.speed).round() as u64).max(1);
    cfg.estimator.thrust_channel = opts.thrust;
    let dir = std::env::temp_dir().join(format!("massest-demo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(io("creating the demo's directory"))?;
    let socket = std::net::UdpSocket::bind("127.0.0.1:0").map_err(io("binding a loopback port"))?;
    let port = socket.local_addr().map_err(io("the loopback port"))?.port();
    let comp = cfg.daemon.component_id;
    let m_ref = cfg.vehicle.reference_mass_kg;
    print(format!(
        "massest demo: daemon on udpin:127.0.0.1:{port} (embedded configuration: limit {:.2} kg at {:.0} %, {:.0} s window),\nsimulated vehicle at {}x real time; the daemon publishes its values at 2 Hz of wall time, alerts at once",
        cfg.alerts.max_mass_kg,
        cfg.alerts.confidence * 100.0,
        cfg.estimator.window_s,
        opts.speed
    ));
    print(if opts.thrust { THRUST_ON } else { THRUST_OFF }.to_string());
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let dopts = DaemonOptions {
        config: cfg,
        link: LinkSpec::UdpIn(socket),
        status_file: None,
        calibration_path: Some(dir.join("calibration.json")),
        notify_systemd: false,
    };
    let daemon = tokio::spawn(daemon::run(dopts, async move {
        let _ = stop_rx.await;
    }));
    let conn: Conn = Arc::new(
        ::mavlink::connect_async::<MavMessage>(&format!("udpout:127.0.0.1:{port}"))
            .await
            .map_err(io("connecting the simulated vehicle"))?,
    );
    let clock = Arc::new(AtomicU64::new(0));
    let (seen_tx, mut seen_rx) = watch::channel(Seen::default());
    let truth = Arc::new(AtomicU64::new(m_ref.to_bits()));
    let log = LogOptions {
        ground_s: GROUND_S,
        ..LogOptions::default()
    };
    let autopilot = autopilot(&log);
    let gcs = tokio::spawn(ground_station::run(
        Station {
            conn: conn.clone(),
            daemon_component: comp,
            clock_us: clock.clone(),
            ground_s: GROUND_S,
            truth: truth.clone(),
            print: print.clone(),
            autopilot: autopilot.clone(),
        },
        seen_tx,
    ));
    let mut tx = Sender::new(conn.clone());

    // be heard, then the ground station's command
    let heard = async {
        loop {
            tx.send(VEHICLE, &heartbeat(false)).await?;
            if seen_rx.borrow().daemon_heartbeats > 0 {
                return Ok::<(), std::io::Error>(());
            }
            let _ = tokio::time::timeout(Duration::from_millis(200), seen_rx.changed()).await;
        }
    };
    tokio::time::timeout(Duration::from_secs(10), heard)
        .await
        .map_err(|_| DemoError::Timeout("the daemon's heartbeat"))?
        .map_err(io("sending to the daemon"))?;
    tx.send(GCS, &calibration_command(m_ref, comp))
        .await
        .map_err(io("sending the calibration command"))?;
    wait_for(
        &mut seen_rx,
        |s| s.calibration_acked,
        "the calibration command's COMMAND_ACK",
    )
    .await?;

    print(format!(
        "\nflight 1: calibration flight at {m_ref:.3} kg, 55 s, roll and pitch manoeuvres"
    ));
    let mut cal = with_thrust_channel(Scenario::paper(m_ref, opts.seed));
    cal.pitch = true;
    clock.store(0, Ordering::Relaxed);
    fly(&mut tx, &autopilot, &cal, &log, opts.speed, &clock)
        .await
        .map_err(io("flying the calibration flight"))?;
    wait_for(&mut seen_rx, |s| s.calibrated, "the calibration").await?;

    print(format!(
        "\nflight 2: 60 s at {m_ref:.3} kg, picks up {:.3} kg at {:.0} s (time since take-off)",
        PAYLOAD.kg, PAYLOAD.at_s
    ));
    print(EXPLAIN.to_string());
    if opts.thrust {
        print(EXPLAIN_THRUST.to_string());
    }
    let mut s =
        with_thrust_channel(Scenario::paper(m_ref, opts.seed.wrapping_add(1)).with_duration(60.0));
    s.pitch = true;
    s.payload = Some(PAYLOAD);
    clock.store(0, Ordering::Relaxed);
    let (truth2, clock2) = (truth.clone(), clock.clone());
    let watcher = tokio::spawn(async move {
        // keeps the ground station's truth column right
        loop {
            let t = clock2.load(Ordering::Relaxed) as f64 * 1e-6 - GROUND_S;
            let m = if t >= PAYLOAD.at_s {
                m_ref + PAYLOAD.kg
            } else {
                m_ref
            };
            truth2.store(m.to_bits(), Ordering::Relaxed);
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    });
    fly(&mut tx, &autopilot, &s, &log, opts.speed, &clock)
        .await
        .map_err(io("flying the second flight"))?;
    watcher.abort();
    let _ = stop_tx.send(());
    let report = daemon.await.map_err(|e| DemoError::Io {
        what: "the daemon task",
        source: std::io::Error::other(e),
    })??;
    gcs.abort();
    let alerts = seen_rx.borrow().alerts;
    let _ = std::fs::remove_dir_all(&dir);
    Ok(DemoReport {
        daemon: report,
        alerts,
    })
}

async fn wait_for(
    rx: &mut watch::Receiver<Seen>,
    done: impl Fn(&Seen) -> bool,
    what: &'static str,
) -> Result<(), DemoError> {
    let wait = async {
        loop {
            if done(&rx.borrow()) || rx.changed().await.is_err() {
                return;
            }
        }
    };
    tokio::time::timeout(Duration::from_secs(ANSWER_S), wait)
        .await
        .map_err(|_| DemoError::Timeout(what))
}
