//! `cargo run --release --example vehicle -- --connect ADDR`: a simulated
//! vehicle on a real link, to try an installation without a drone and to
//! load-test the daemon (docs/perf-daemon.sh): it flies the paper scenario
//! at `--speed` times real time, optionally telling the daemon first that
//! the flight is a calibration flight. It streams the thrust channel's
//! messages as an ArduCopter does (SERVO_OUTPUT_RAW, SYS_STATUS,
//! BATTERY_STATUS at the rates the daemon asks for, PARAM_VALUE on
//! request) unless `--no-thrust`. A test tool, not part of the shipped
//! binary.

use anyhow::{Context, bail};
use clap::Parser;
use massest::daemon::link::Conn;
use massest::demo::vehicle::{
    GCS, Sender, VEHICLE, answer, autopilot, calibration_command, fly, with_thrust_channel,
};
use massest::mavlink::dialect::MavMessage;
use massest::mavlink::flight_log::LogOptions;
use massest::sim::{PayloadStep, Scenario};
use std::sync::Arc;
use std::sync::atomic::AtomicU64;

/// A simulated vehicle on a real link.
#[derive(Debug, Parser)]
pub struct Args {
    /// The daemon's link, e.g. udpout:127.0.0.1:14550.
    #[arg(long)]
    pub connect: String,
    /// Mass, kg.
    #[arg(long, default_value_t = 0.455)]
    pub mass: f64,
    /// Flight time, s.
    #[arg(long, default_value_t = 55.0)]
    pub duration: f64,
    /// Speed-up over real time (0 = as fast as possible).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Time of a payload change, s into the flight.
    #[arg(long)]
    pub payload_at: Option<f64>,
    /// Mass of the payload change, kg.
    #[arg(long, allow_negative_numbers = true)]
    pub payload_kg: Option<f64>,
    /// Tell the daemon first that the flight is a calibration flight at --mass.
    #[arg(long)]
    pub calibration_flight: bool,
    /// Flights to fly one after the other.
    #[arg(long, default_value_t = 1)]
    pub repeat: u32,
    /// The daemon's component id (default: the embedded configuration's).
    #[arg(long)]
    pub component: Option<u8>,
    /// Leave out the thrust channel's messages (motors, battery, parameters).
    #[arg(long)]
    pub no_thrust: bool,
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    let component = a
        .component
        .unwrap_or(massest::config::Config::embedded().daemon.component_id);
    if !massest::config::valid_address(&a.connect) {
        bail!("--connect {}: not a link address", a.connect);
    }
    let speed_ok = a.speed.is_finite() && a.speed >= 0.0;
    let mass_ok = a.mass > 0.0 && a.mass <= 100.0;
    if !speed_ok || !mass_ok || !(5.0..=3600.0).contains(&a.duration) {
        bail!("--speed >= 0, --mass in (0, 100] kg, --duration in [5, 3600] s");
    }
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()?
        .block_on(async {
            let conn: Conn = Arc::new(
                mavlink::connect_async::<MavMessage>(&a.connect)
                    .await
                    .with_context(|| format!("connecting {}", a.connect))?,
            );
            let mut tx = Sender::new(conn.clone());
            let log = LogOptions::default();
            let ap = autopilot(&log);
            // answer the daemon's requests as an autopilot; drain the rest,
            // so that its sends never back up
            let (rx, rap, mut reply) = (conn.clone(), ap.clone(), Sender::new(conn.clone()));
            tokio::spawn(async move {
                use mavlink::AsyncMavConnection;
                loop {
                    if let Ok((_, m)) = rx.recv().await {
                        answer(&mut reply, &rap, &m).await;
                    }
                }
            });
            let clock = Arc::new(AtomicU64::new(0));
            for k in 0..a.repeat.max(1) {
                let mut s = Scenario::paper(a.mass, a.seed.wrapping_add(u64::from(k)))
                    .with_duration(a.duration);
                s.pitch = true;
                if !a.no_thrust {
                    s = with_thrust_channel(s);
                }
                s.payload = a
                    .payload_at
                    .zip(a.payload_kg)
                    .map(|(at_s, kg)| PayloadStep { at_s, kg });
                tx.send(VEHICLE, &massest::mavlink::flight_log::heartbeat(false))
                    .await?;
                if a.calibration_flight && k == 0 {
                    tx.send(GCS, &calibration_command(a.mass, component))
                        .await?;
                }
                fly(&mut tx, &ap, &s, &log, a.speed, &clock).await?;
            }
            println!("sent {} frames", tx.sent);
            anyhow::Ok(())
        })
}
