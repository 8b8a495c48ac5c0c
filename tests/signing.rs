//! MAVLink 2 signing: a signed stream with the right key is used (and the
//! daemon's frames come back signed); a wrong key and unsigned frames are
//! dropped and counted when signing is required; a calibration command is
//! never accepted unsigned; a key file others can read stops start-up.
//! The sending side uses the mavlink crate's own signing.

use massest::config::Config;
use massest::daemon::link::Conn;
use massest::daemon::{DaemonError, DaemonOptions, link::LinkSpec, run};
use massest::demo::vehicle::{GCS, Sender, VEHICLE, calibration_command};
use massest::mavlink::dialect::{MavCmd, MavMessage, MavResult};
use massest::mavlink::flight_log::heartbeat;
use mavlink::{AsyncMavConnection, SigningConfig};
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

const KEY: [u8; 32] = [7; 32];
const OTHER: [u8; 32] = [9; 32];

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("massest-sign-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn key_file(d: &Path, mode: u32) -> PathBuf {
    let p = d.join("key");
    std::fs::write(&p, KEY).unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(mode)).unwrap();
    p
}

struct Running {
    port: u16,
    status: PathBuf,
    stop: tokio::sync::oneshot::Sender<()>,
    task: tokio::task::JoinHandle<Result<massest::daemon::Report, DaemonError>>,
}

fn start(d: &Path, require: bool) -> Running {
    let mut config = Config::load(None).unwrap();
    config.signing.key_file = key_file(d, 0o600).display().to_string();
    config.signing.require_signed = require;
    // frames come faster than real time
    config.daemon.udp_drain_ms = 2;
    let sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = sock.local_addr().unwrap().port();
    let status = d.join("status.json");
    let (stop, rx) = tokio::sync::oneshot::channel::<()>();
    let opts = DaemonOptions {
        config,
        link: LinkSpec::UdpIn(sock),
        status_file: Some(status.clone()),
        calibration_path: None,
        notify_systemd: false,
    };
    let task = tokio::spawn(run(opts, async move {
        let _ = rx.await;
    }));
    Running {
        port,
        status,
        stop,
        task,
    }
}

async fn vehicle(port: u16, key: Option<[u8; 32]>) -> Conn {
    let mut c = mavlink::connect_async::<MavMessage>(&format!("udpout:127.0.0.1:{port}"))
        .await
        .unwrap();
    c.set_protocol_version(mavlink::MavlinkVersion::V2);
    if let Some(k) = key {
        c.setup_signing(Some(SigningConfig::new(k, 0, true, false)));
    }
    Arc::new(c)
}

/// Sends heartbeats until `pick` finds what it wants among the frames received.
async fn until<T>(
    conn: &Conn,
    secs: u64,
    what: &str,
    mut pick: impl FnMut(&MavMessage) -> Option<T>,
) -> T {
    let mut tx = Sender::new(conn.clone());
    let wait = async {
        loop {
            tx.send(VEHICLE, &heartbeat(false)).await.unwrap();
            if let Ok(Ok((_, m))) =
                tokio::time::timeout(Duration::from_millis(200), conn.recv()).await
                && let Some(t) = pick(&m)
            {
                return t;
            }
        }
    };
    tokio::time::timeout(Duration::from_secs(secs), wait)
        .await
        .unwrap_or_else(|_| panic!("timed out: {what}"))
}

/// Sends the ground station's calibration command and returns its ACK's result.
async fn calibration_ack(v: &Conn) -> MavResult {
    let mut tx = Sender::new(v.clone());
    tx.send(GCS, &calibration_command(0.455, 191))
        .await
        .unwrap();
    until(v, 10, "the ACK", |m| match m {
        MavMessage::COMMAND_ACK(a) if a.command == MavCmd::MAV_CMD_USER_1 => Some(a.result),
        _ => None,
    })
    .await
}

async fn status_until(
    path: &Path,
    secs: u64,
    what: &str,
    cond: impl Fn(&serde_json::Value) -> bool,
) {
    let wait = async {
        loop {
            if let Ok(t) = std::fs::read_to_string(path)
                && let Ok(v) = serde_json::from_str::<serde_json::Value>(&t)
                && cond(&v)
            {
                return;
            }
            // a pause between looks at the file (rewritten once a second),
            // not a synchronisation: the condition is
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    };
    tokio::time::timeout(Duration::from_secs(secs), wait)
        .await
        .unwrap_or_else(|_| panic!("timed out: {what}"));
}

#[tokio::test]
async fn right_key_is_used_and_answered_signed() {
    let d = dir("right");
    let r = start(&d, true);
    let v = vehicle(r.port, Some(KEY)).await;
    // the vehicle's connection verifies: a heartbeat back proves it was signed with our key
    until(&v, 10, "the daemon's signed heartbeat", |m| matches!(m, MavMessage::HEARTBEAT(h) if h.autopilot == massest::mavlink::dialect::MavAutopilot::MAV_AUTOPILOT_INVALID).then_some(())).await;
    let ack = calibration_ack(&v).await;
    assert_eq!(ack, MavResult::MAV_RESULT_ACCEPTED);
    status_until(&r.status, 30, "counters", |s| {
        s["signed_valid"].as_u64() > Some(0) && s["bad_signature"] == 0
    })
    .await;
    let _ = r.stop.send(());
    r.task.await.unwrap().unwrap();
    std::fs::remove_dir_all(&d).ok();
}

#[tokio::test]
async fn wrong_key_and_unsigned_frames_are_dropped_and_counted() {
    let d = dir("wrong");
    let r = start(&d, true);
    let wrong = vehicle(r.port, Some(OTHER)).await;
    let unsigned = vehicle(r.port, None).await;
    let (mut a, mut b) = (Sender::new(wrong), Sender::new(unsigned));
    // three frames of each, then the daemon's own count of them: the
    // status file is the receiver's word that it read them
    for _ in 0..3 {
        a.send(VEHICLE, &heartbeat(true)).await.unwrap();
        b.send(VEHICLE, &heartbeat(true)).await.unwrap();
    }
    status_until(&r.status, 30, "drops counted", |s| {
        s["bad_signature"].as_u64() > Some(2)
            && s["unsigned"].as_u64() > Some(2)
            && s["vehicle"].is_null()
            && s["messages"]["read"] == 0
    })
    .await;
    let _ = r.stop.send(());
    r.task.await.unwrap().unwrap();
    std::fs::remove_dir_all(&d).ok();
}

#[tokio::test]
async fn unsigned_calibration_command_is_refused_even_when_signing_is_optional() {
    let d = dir("optional");
    let r = start(&d, false);
    let v = vehicle(r.port, None).await;
    until(&v, 10, "the daemon's heartbeat", |m| {
        matches!(m, MavMessage::HEARTBEAT(_)).then_some(())
    })
    .await;
    let ack = calibration_ack(&v).await;
    assert_eq!(ack, MavResult::MAV_RESULT_DENIED);
    let _ = r.stop.send(());
    r.task.await.unwrap().unwrap();
    std::fs::remove_dir_all(&d).ok();
}

#[tokio::test]
async fn a_key_others_can_read_stops_start_up() {
    let d = dir("perm");
    let mut config = Config::load(None).unwrap();
    config.signing.key_file = key_file(&d, 0o644).display().to_string();
    let opts = DaemonOptions {
        config,
        link: LinkSpec::Address("udpin:127.0.0.1:0".into()),
        status_file: None,
        calibration_path: None,
        notify_systemd: false,
    };
    let e = run(opts, std::future::pending::<()>()).await.unwrap_err();
    assert!(matches!(e, DaemonError::Signing { .. }), "{e}");
    assert!(e.to_string().contains("chmod 600"));
    std::fs::remove_dir_all(&d).ok();
}
