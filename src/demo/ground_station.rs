//! The demo's ground station: what a GCS shows of the daemon (its
//! STATUSTEXTs and NAMED_VALUE_FLOATs, one line a second of flight), and
//! the autopilot's side of the link ([`Autopilot`]: stream requests
//! acknowledged and kept, parameter reads answered).

use super::autopilot::Autopilot;
use super::vehicle::{Sender, answer};
use crate::daemon::link::Conn;
use crate::mavlink::dialect::{MavCmd, MavMessage, MavResult};
use ::mavlink::{AsyncMavConnection, Message};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use tokio::sync::watch;

/// The published values, in the order a line shows them; the daemon
/// sends MASS_EKF last of a set, so it ends a line.
pub const VALUES: [&str; 5] = ["MASS", "MASS_SD", "DMASS", "MASS_EKF", "MASS_THR"];
/// MASS_EKF's place in [`VALUES`].
const LAST: usize = 3;

/// What the ground station has seen.
#[derive(Debug, Clone, Default)]
pub struct Seen {
    /// Heartbeats of the daemon.
    pub daemon_heartbeats: u64,
    /// The calibration command was accepted.
    pub calibration_acked: bool,
    /// The daemon said it calibrated.
    pub calibrated: bool,
    /// WARNING and CRITICAL texts.
    pub alerts: u64,
}

/// What the ground station needs to know.
pub struct Station {
    /// The link (shared with the simulated vehicle).
    pub conn: Conn,
    /// The daemon's component id.
    pub daemon_component: u8,
    /// Flight time of the simulated vehicle, us (the lines' time).
    pub clock_us: Arc<AtomicU64>,
    /// Time on the ground before take-off, s (subtracted: lines show time since take-off).
    pub ground_s: f64,
    /// The true mass, kg (f64 bits), for the lines' truth column.
    pub truth: Arc<AtomicU64>,
    /// Where lines go.
    pub print: Arc<dyn Fn(String) + Send + Sync>,
    /// The vehicle's autopilot (answers the daemon's requests).
    pub autopilot: Arc<Autopilot>,
}

/// Runs until aborted.
pub async fn run(st: Station, seen: watch::Sender<Seen>) {
    let mut tx = Sender::new(st.conn.clone());
    let mut values: [Option<f32>; 5] = [None; 5];
    let mut last_line = f64::NEG_INFINITY;
    let mut params_said = false;
    loop {
        let Ok((h, msg)) = st.conn.recv().await else {
            continue;
        };
        let t = st.clock_us.load(Ordering::Relaxed) as f64 * 1e-6 - st.ground_s;
        if h.component_id != st.daemon_component && !matches!(msg, MavMessage::COMMAND_LONG(_)) {
            continue;
        }
        match &msg {
            MavMessage::HEARTBEAT(_) => seen.send_modify(|s| s.daemon_heartbeats += 1),
            MavMessage::COMMAND_ACK(a) if a.command == MavCmd::MAV_CMD_USER_1 => {
                (st.print)(format!(
                    "ground station: calibration command {:?}",
                    a.result
                ));
                seen.send_modify(|s| {
                    s.calibration_acked = a.result == MavResult::MAV_RESULT_ACCEPTED
                });
            }
            MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => {
                let id = c.param1 as u32;
                let name = MavMessage::default_message_from_id(id)
                    .map_or_else(|| format!("message {id}"), |m| m.message_name().to_string());
                (st.print)(format!(
                    "vehicle: asked for {name} at {:.0} Hz: accepted",
                    1e6 / f64::from(c.param2.max(1.0))
                ));
                answer(&mut tx, &st.autopilot, &msg).await;
            }
            MavMessage::PARAM_REQUEST_READ(_) => {
                if !std::mem::replace(&mut params_said, true) {
                    (st.print)(
                        "vehicle: asked for the thrust curve's parameters (PARAM_REQUEST_READ): \
                         answering those an ArduCopter has"
                            .into(),
                    );
                }
                answer(&mut tx, &st.autopilot, &msg).await;
            }
            MavMessage::STATUSTEXT(txt) => {
                let text = txt.text.to_str().unwrap_or("?").to_string();
                let sev = format!("{:?}", txt.severity)
                    .trim_start_matches("MAV_SEVERITY_")
                    .to_string();
                (st.print)(format!("{t:>7.1} s  {sev:<8} {text}"));
                seen.send_modify(|s| {
                    s.calibrated |= text.starts_with("Calibrated");
                    if sev == "WARNING" || sev == "CRITICAL" {
                        s.alerts += 1;
                    }
                });
            }
            MavMessage::NAMED_VALUE_FLOAT(v) => {
                let i = VALUES
                    .iter()
                    .position(|n| v.name.to_str().is_ok_and(|s| s == *n));
                if let Some(i) = i {
                    values[i] = Some(v.value);
                }
                if i == Some(LAST) {
                    if t - last_line >= 1.0 {
                        last_line = t;
                        let truth = f64::from_bits(st.truth.load(Ordering::Relaxed));
                        (st.print)(line(t, &values, truth));
                    }
                    // a value not sent in the next set is not shown
                    values = [None; 5];
                }
            }
            _ => {}
        }
    }
}

fn line(t: f64, v: &[Option<f32>; 5], truth: f64) -> String {
    let f = |v: Option<f32>, sign: bool| match v {
        Some(x) if sign => format!("{x:+.4}"),
        Some(x) => format!("{x:.4}"),
        None => "-".into(),
    };
    let thrust = v[4].map_or_else(String::new, |m| format!("  MASS_THR {}", f(Some(m), false)));
    format!(
        "{t:>7.1} s  MASS {} kg  MASS_SD {}  DMASS {}  MASS_EKF {}{thrust}   (truth {truth:.3})",
        f(v[0], false),
        f(v[1], false),
        f(v[2], true),
        f(v[3], false),
    )
}
