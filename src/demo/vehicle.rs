//! A simulated vehicle on a real link, for the demo and the end-to-end
//! tests: the paper scenario's messages (the same sequence a tlog of the
//! flight holds) sent as MAVLink frames, paced at `speed` times real time,
//! at the stream rates the daemon asked the [`Autopilot`] for, and a ground
//! station's commands from the same socket. [`with_thrust_channel`] gives
//! a flight the vertical channel an ArduCopter streams (SERVO_OUTPUT_RAW,
//! SYS_STATUS, BATTERY_STATUS, and its parameters on request).

use super::autopilot::{Autopilot, Pacer};
use crate::daemon::link::Conn;
use crate::mavlink::dialect::{COMMAND_LONG_DATA, MavCmd, MavMessage};
use crate::mavlink::flight_log::{LogOptions, flight_messages};
use crate::sim::{Scenario, VerticalScenario, simulate};
use ::mavlink::{AsyncMavConnection, MavHeader};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;
use tokio::time::Instant;

/// The vehicle's and the ground station's ids.
pub const VEHICLE: (u8, u8) = (1, 1);
/// A ground station's ids.
pub const GCS: (u8, u8) = (255, 190);

/// Sends frames as one system; counts what it sent.
pub struct Sender {
    conn: Conn,
    seq: u8,
    /// Frames sent.
    pub sent: u64,
}

impl Sender {
    /// A sender on `conn`.
    pub fn new(conn: Conn) -> Self {
        Self {
            conn,
            seq: 0,
            sent: 0,
        }
    }

    /// Sends one message as `from`.
    pub async fn send(&mut self, from: (u8, u8), msg: &MavMessage) -> std::io::Result<()> {
        let h = MavHeader {
            system_id: from.0.into(),
            component_id: from.1,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        self.sent += 1;
        self.conn
            .send(&h, msg)
            .await
            .map(|_| ())
            .map_err(|e| std::io::Error::other(e.to_string()))
    }
}

/// The ground station's MAV_CMD_USER_1: "the coming flight is a calibration flight at `kg`".
pub fn calibration_command(kg: f64, daemon_component: u8) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: kg as f32,
        command: MavCmd::MAV_CMD_USER_1,
        target_system: VEHICLE.0,
        target_component: daemon_component,
        ..Default::default()
    })
}

/// `scenario` with the vertical (thrust) channel of the paper's quad: the
/// motors, the battery (sized for the flight) and the altitude hold.
pub fn with_thrust_channel(mut scenario: Scenario) -> Scenario {
    let duration_s = scenario.n as f64 * scenario.ts;
    scenario.vertical =
        Some(VerticalScenario::quad(scenario.nominal_mass).with_battery_for(duration_s));
    scenario
}

/// The simulated autopilot of `opts`'s curve on a quad.
pub fn autopilot(opts: &LogOptions) -> Arc<Autopilot> {
    Arc::new(Autopilot::new(opts.curve, 4))
}

/// Answers `msg` as `autopilot` (a stream request, a parameter read);
/// true when it was one of those.
pub async fn answer(tx: &mut Sender, autopilot: &Autopilot, msg: &MavMessage) -> bool {
    match autopilot.answer(msg) {
        Some(reply) => {
            let _ = tx.send(VEHICLE, &reply).await;
            true
        }
        None => false,
    }
}

/// Flies `scenario` over the link, paced at `speed` times real time
/// (0: as fast as possible) and at the rates asked of `autopilot`;
/// `clock_us` follows the flight's time.
pub async fn fly(
    tx: &mut Sender,
    autopilot: &Autopilot,
    scenario: &Scenario,
    opts: &LogOptions,
    speed: f64,
    clock_us: &Arc<AtomicU64>,
) -> std::io::Result<()> {
    let flight = simulate(scenario);
    let start = Instant::now();
    let base = clock_us.load(Ordering::Relaxed);
    let mut pacer = Pacer::default();
    for (t_us, msg) in flight_messages(scenario, &flight, opts) {
        if !pacer.keep(autopilot, t_us, &msg) {
            continue;
        }
        if speed > 0.0 {
            let due = start + Duration::from_secs_f64(t_us as f64 * 1e-6 / speed);
            if due > Instant::now() + Duration::from_millis(1) {
                tokio::time::sleep_until(due).await;
            }
        }
        clock_us.store(base + t_us, Ordering::Relaxed);
        tx.send(VEHICLE, &msg).await?;
    }
    Ok(())
}
