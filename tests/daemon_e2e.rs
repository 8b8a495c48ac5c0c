//! The daemon end to end over loopback, on ports the OS chooses: a
//! simulated vehicle flies a calibration flight and a payload flight; the
//! ground station sees the heartbeat, the stream requests, MASS near the
//! truth, the payload warning and LAND NOW after the step and nothing of the
//! kind before it, "no IMU data" when the stream stops, and a restarted
//! daemon loads the calibration. No sleeps as synchronisation: every wait
//! is on a message (or the status file), with a timeout.

use massest::config::Config;
use massest::daemon::link::Conn;
use massest::daemon::{DaemonOptions, Report, link::LinkSpec, run};
use massest::demo::autopilot::Autopilot;
use massest::demo::vehicle::{
    GCS, Sender, VEHICLE, answer, autopilot, calibration_command, fly, with_thrust_channel,
};
use massest::mavlink::dialect::{MavCmd, MavMessage, MavResult, MavType};
use massest::mavlink::flight_log::{LogOptions, heartbeat};
use massest::sim::{PayloadStep, Scenario};
use mavlink::{AsyncMavConnection, MavlinkVersion};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::sync::{oneshot, watch};

const SPEED: f64 = 25.0;
const GROUND_S: f64 = 5.0;
const STEP: PayloadStep = PayloadStep {
    at_s: 25.0,
    kg: 0.127,
};
/// One daemon test at a time: each drives thousands of frames a second.
static SERIAL: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

/// What the ground station received: (flight time since take-off, message, sender component).
#[derive(Default)]
struct Log {
    items: Vec<(f64, MavMessage, u8)>,
}

fn texts(log: &Log) -> Vec<(f64, String, String)> {
    log.items
        .iter()
        .filter_map(|(t, m, _)| match m {
            MavMessage::STATUSTEXT(s) => Some((
                *t,
                format!("{:?}", s.severity),
                s.text.to_str().unwrap_or("").to_string(),
            )),
            _ => None,
        })
        .collect()
}

fn values(log: &Log, name: &str) -> Vec<(f64, f64)> {
    log.items
        .iter()
        .filter_map(|(t, m, _)| match m {
            MavMessage::NAMED_VALUE_FLOAT(v) if v.name.to_str().is_ok_and(|n| n == name) => {
                Some((*t, f64::from(v.value)))
            }
            _ => None,
        })
        .collect()
}

struct Harness {
    conn: Conn,
    tx: Sender,
    clock: Arc<AtomicU64>,
    autopilot: Arc<Autopilot>,
    log: Arc<Mutex<Log>>,
    seen: watch::Receiver<u64>,
    stop: Option<oneshot::Sender<()>>,
    daemon: tokio::task::JoinHandle<Result<Report, massest::daemon::DaemonError>>,
}

impl Harness {
    async fn start(
        link: LinkSpec,
        vehicle_addr: String,
        version: MavlinkVersion,
        cal: &Path,
        status: Option<PathBuf>,
    ) -> Self {
        let mut config = Config::load(None).unwrap();
        config.daemon.no_imu_s = 1.0;
        Self::start_with(config, link, vehicle_addr, version, cal, status).await
    }

    async fn start_with(
        config: Config,
        link: LinkSpec,
        vehicle_addr: String,
        version: MavlinkVersion,
        cal: &Path,
        status: Option<PathBuf>,
    ) -> Self {
        let (stop_tx, stop_rx) = oneshot::channel::<()>();
        let mut config = config;
        // the vehicle flies at 25x: read the link as often in flight time
        config.daemon.udp_drain_ms = 4;
        let opts = DaemonOptions {
            config,
            link,
            status_file: status,
            calibration_path: Some(cal.to_path_buf()),
            notify_systemd: false,
        };
        let daemon = tokio::spawn(run(opts, async move {
            let _ = stop_rx.await;
        }));
        let mut c = mavlink::connect_async::<MavMessage>(&vehicle_addr)
            .await
            .expect("vehicle link");
        c.set_protocol_version(version);
        c.set_allow_recv_any_version(true);
        let conn: Conn = Arc::new(c);
        let clock = Arc::new(AtomicU64::new(0));
        let log = Arc::new(Mutex::new(Log::default()));
        let (seen_tx, seen) = watch::channel(0u64);
        let ap = autopilot(&log_options());
        let (rc, rclock, rlog, rap) = (conn.clone(), clock.clone(), log.clone(), ap.clone());
        tokio::spawn(async move {
            let mut ack = Sender::new(rc.clone());
            loop {
                let Ok((h, m)) = rc.recv().await else {
                    continue;
                };
                // stream requests acknowledged, parameters answered
                answer(&mut ack, &rap, &m).await;
                let t = rclock.load(Ordering::Relaxed) as f64 * 1e-6 - GROUND_S;
                rlog.lock().unwrap().items.push((t, m, h.component_id));
                seen_tx.send_modify(|n| *n += 1);
            }
        });
        Self {
            tx: Sender::new(conn.clone()),
            conn,
            clock,
            autopilot: ap,
            log,
            seen,
            stop: Some(stop_tx),
            daemon,
        }
    }

    /// Waits until `cond` holds on the log, sending a vehicle heartbeat now and then.
    async fn until(&mut self, what: &str, secs: u64, cond: impl Fn(&Log) -> bool) {
        let wait = async {
            loop {
                if cond(&self.log.lock().unwrap()) {
                    return;
                }
                let _ = self.tx.send(VEHICLE, &heartbeat(false)).await;
                let _ = tokio::time::timeout(Duration::from_millis(100), self.seen.changed()).await;
            }
        };
        tokio::time::timeout(Duration::from_secs(secs), wait)
            .await
            .unwrap_or_else(|_| panic!("timed out waiting for {what}"));
    }

    /// Waits for the daemon's heartbeat.
    async fn heard(&mut self) {
        self.until("the daemon's heartbeat", 30, |l| {
            l.items
                .iter()
                .any(|(_, m, c)| *c == 191 && matches!(m, MavMessage::HEARTBEAT(_)))
        })
        .await;
    }

    async fn fly(&mut self, s: &Scenario) {
        self.clock.store(0, Ordering::Relaxed);
        fly(
            &mut self.tx,
            &self.autopilot,
            s,
            &log_options(),
            SPEED,
            &self.clock,
        )
        .await
        .expect("flight");
    }

    async fn stop(mut self) -> Report {
        let _ = self.stop.take().unwrap().send(());
        let r = self.daemon.await.unwrap().unwrap();
        drop(self.conn);
        r
    }
}

fn log_options() -> LogOptions {
    LogOptions {
        ground_s: GROUND_S,
        ..LogOptions::default()
    }
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("massest-e2e-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Calibration flight, then a payload flight; the assertions of the issue.
async fn calibrate_then_payload(h: &mut Harness) {
    h.heard().await;
    {
        let l = h.log.lock().unwrap();
        let hb = l.items.iter().find_map(|(_, m, c)| match m {
            MavMessage::HEARTBEAT(hb) if *c == 191 => Some(hb.clone()),
            _ => None,
        });
        assert_eq!(hb.unwrap().mavtype, MavType::MAV_TYPE_ONBOARD_CONTROLLER);
        let asked: Vec<u32> = l
            .items
            .iter()
            .filter_map(|(_, m, _)| match m {
                MavMessage::COMMAND_LONG(c)
                    if c.command == MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL =>
                {
                    Some(c.param1 as u32)
                }
                _ => None,
            })
            .collect();
        assert!(
            asked.contains(&27) && asked.contains(&65),
            "stream requests: {asked:?}"
        );
    }
    h.tx.send(GCS, &calibration_command(0.455, 191))
        .await
        .unwrap();
    h.until("the calibration ACK", 30, |l| {
        l.items.iter().any(|(_, m, _)| matches!(m, MavMessage::COMMAND_ACK(a) if a.command == MavCmd::MAV_CMD_USER_1 && a.result == MavResult::MAV_RESULT_ACCEPTED))
    })
    .await;
    let mut cal = Scenario::paper(0.455, 31);
    cal.pitch = true;
    h.fly(&cal).await;
    h.until("the calibration", 30, |l| {
        texts(l).iter().any(|t| t.2.starts_with("Calibrated"))
    })
    .await;
    h.log.lock().unwrap().items.clear();

    let mut s = Scenario::paper(0.455, 32).with_duration(60.0);
    s.pitch = true;
    s.payload = Some(STEP);
    h.fly(&s).await;
    h.until("LAND NOW", 30, |l| {
        texts(l).iter().any(|t| t.2.starts_with("LAND NOW"))
    })
    .await;
    let l = h.log.lock().unwrap();
    let alerts: Vec<_> = texts(&l)
        .into_iter()
        .filter(|t| t.1.contains("WARNING") || t.1.contains("CRITICAL"))
        .collect();
    assert!(
        alerts.iter().all(|a| a.0 > STEP.at_s),
        "nothing before the step: {alerts:?}"
    );
    assert!(
        alerts.iter().any(|a| a.2.starts_with("Payload +")),
        "{alerts:?}"
    );
    // values come at 2 Hz of wall time, every 12.5 s of flight at 25x: the
    // first estimate exists from 10 s, so [10, 25) always holds one
    let mass = values(&l, "MASS");
    let sd = values(&l, "MASS_SD");
    let before: Vec<_> = mass
        .iter()
        .zip(&sd)
        .filter(|(m, _)| m.0 >= 10.0 && m.0 < STEP.at_s)
        .collect();
    assert!(
        !before.is_empty(),
        "MASS published before the step: {mass:?}"
    );
    for (m, s) in before {
        assert!(
            (m.1 - 0.455).abs() < 4.0 * s.1,
            "before the step: {} +- {}",
            m.1,
            s.1
        );
    }
    let (last, last_sd) = (mass.last().unwrap().1, sd.last().unwrap().1);
    assert!(
        (last - 0.582).abs() < 4.0 * last_sd,
        "after the step: {last} +- {last_sd}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn udp_calibration_payload_no_imu_and_restart() {
    let _one = SERIAL.lock().await;
    let dir = temp("udp");
    let cal = dir.join("calibration.json");
    let sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = format!("udpout:{}", sock.local_addr().unwrap());
    let mut h = Harness::start(LinkSpec::UdpIn(sock), addr, MavlinkVersion::V2, &cal, None).await;
    calibrate_then_payload(&mut h).await;
    // the stream stops: heartbeats only
    h.until("no IMU data", 30, |l| {
        texts(l)
            .iter()
            .any(|t| t.2 == "Mass estimator: no IMU data")
    })
    .await;
    let report = h.stop().await;
    assert!(
        report.samples > 20_000 && report.queue_drops == 0,
        "{report:?}"
    );
    assert!(cal.exists(), "the calibration flight was saved");

    // a restart loads the calibration
    let status = dir.join("status.json");
    let sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = format!("udpout:{}", sock.local_addr().unwrap());
    let mut h = Harness::start(
        LinkSpec::UdpIn(sock),
        addr,
        MavlinkVersion::V2,
        &cal,
        Some(status.clone()),
    )
    .await;
    let st = status.clone();
    h.until("the status file", 30, move |_| {
        std::fs::read_to_string(&st)
            .is_ok_and(|t| t.contains("\"calibrated\": true") && t.contains("\"vehicle\": 1"))
    })
    .await;
    h.stop().await;
    std::fs::remove_dir_all(&dir).ok();
}

/// Over TCP with a MAVLink 1 vehicle; `land_action = "land"` also sends
/// NAV_LAND; an extra output link gets the same messages; after a link
/// loss the streams are requested again.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn tcp_link_with_a_mavlink1_vehicle_land_action_and_outputs() {
    let _one = SERIAL.lock().await;
    let dir = temp("tcp");
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = format!("tcpout:{}", listener.local_addr().unwrap());
    let gcs = tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap();
    let mut config = Config::load(None).unwrap();
    config.alerts.land_action = massest::config::LandAction::Land;
    config.daemon.link_timeout_s = 1.0;
    config.link.outputs = vec![format!("udpout:{}", gcs.local_addr().unwrap())];
    let status = dir.join("status.json");
    let mut h = Harness::start_with(
        config,
        LinkSpec::TcpIn(listener),
        addr,
        MavlinkVersion::V1,
        &dir.join("cal.json"),
        Some(status.clone()),
    )
    .await;
    calibrate_then_payload(&mut h).await;
    h.until("NAV_LAND", 30, |l| {
        l.items.iter().any(|(_, m, _)| matches!(m, MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_NAV_LAND && c.target_system == 1))
    })
    .await;
    // the output link heard the daemon too
    let mut buf = [0u8; 512];
    let n = tokio::time::timeout(Duration::from_secs(5), gcs.recv(&mut buf))
        .await
        .expect("output link")
        .unwrap();
    assert!(
        n > 0 && buf[0] == 0xFD,
        "a MAVLink 2 frame on the output link"
    );
    // a link loss (no heartbeat for longer than link_timeout_s), then the vehicle is back
    let requests = |l: &Log| {
        l.items
            .iter()
            .filter(|(_, m, _)| matches!(m, MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL))
            .count()
    };
    let before = requests(&h.log.lock().unwrap());
    // silence (the test sends nothing) until the daemon's status file
    // says the link is lost
    let lost = async {
        loop {
            let t = std::fs::read_to_string(&status).unwrap_or_default();
            if t.contains("\"link_up\": false") {
                return;
            }
            // a pause between looks at the file (rewritten once a second),
            // not a synchronisation: the file's word is
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    };
    tokio::time::timeout(Duration::from_secs(30), lost)
        .await
        .expect("the daemon never said the link was lost");
    h.until("streams requested again", 30, move |l| requests(l) > before)
        .await;
    let report = h.stop().await;
    assert_eq!(report.queue_drops, 0);
    std::fs::remove_dir_all(&dir).ok();
}

/// GIVEN the same frames WHEN replayed from a tlog and WHEN flown live to
/// a daemon on loopback (25x real time) THEN both make the same decisions
/// at the same sensor times: the same alerts (severity, text, sensor time)
/// and the same final mass, to the bit. One driver decides in both.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn replay_and_live_daemon_decide_alike() {
    let _one = SERIAL.lock().await;
    let dir = temp("equal");
    let cal_path = dir.join("calibration.json");
    let cfg = Config::embedded();
    let mut c = Scenario::paper(0.455, 41);
    c.pitch = true;
    let ccfg = massest::settings::calibrate(&cfg, None);
    let cal = massest::calibrate::calibrate_samples(
        "cal",
        0.455,
        massest::sim::simulate(&c).samples(),
        &ccfg,
        0,
    )
    .unwrap();
    cal.save(&cal_path).unwrap();

    let mut s = Scenario::paper(0.455, 42).with_duration(60.0);
    s.pitch = true;
    s.payload = Some(STEP);
    let opts = LogOptions {
        ground_s: GROUND_S,
        ..LogOptions::default()
    };
    let mut tlog = Vec::new();
    massest::logs::simulated::write_flight(&mut tlog, &s, &massest::sim::simulate(&s), &opts)
        .unwrap();
    let mut last_mass = None;
    let replayed = massest::replay::replay(
        &tlog[..],
        "same.tlog",
        &massest::settings::replay(&cfg),
        Some(&cal),
        |r| last_mass = r.mass_kg.or(last_mass),
    )
    .unwrap();
    assert!(
        replayed
            .alerts
            .iter()
            .any(|a| a.text.starts_with("LAND NOW")),
        "{:?}",
        replayed.alerts
    );

    let status = dir.join("status.json");
    let sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = format!("udpout:{}", sock.local_addr().unwrap());
    let mut h = Harness::start_with(
        cfg.clone(),
        LinkSpec::UdpIn(sock),
        addr,
        MavlinkVersion::V2,
        &cal_path,
        Some(status.clone()),
    )
    .await;
    h.until("the daemon's heartbeat", 30, |l| {
        l.items
            .iter()
            .any(|(_, m, _)| matches!(m, MavMessage::HEARTBEAT(_)))
    })
    .await;
    h.fly(&s).await;
    h.until("LAND NOW", 30, |l| {
        texts(l).iter().any(|t| t.2.starts_with("LAND NOW"))
    })
    .await;
    // the end of the flight (its disarm) decided too: wait for the last
    // heartbeat's effect through the status file, then stop
    let report = h.stop().await;
    assert_eq!(report.queue_drops, 0, "{report:?}");
    let st: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&status).unwrap()).unwrap();
    let live: Vec<(f64, String, String)> = st["recent_alerts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| {
            (
                a["t_s"].as_f64().unwrap(),
                a["severity"].as_str().unwrap().to_string(),
                a["text"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    let replay_alerts: Vec<(f64, String, String)> = replayed
        .alerts
        .iter()
        .map(|a| {
            (
                a.sensor_t_s,
                serde_json::to_value(a.severity)
                    .unwrap()
                    .as_str()
                    .unwrap()
                    .to_string(),
                a.text.clone(),
            )
        })
        .collect();
    assert_eq!(live, replay_alerts);
    let live_mass = st["estimate"]["mass_kg"].as_f64().unwrap();
    assert_eq!(Some(live_mass), last_mass, "final mass");
    std::fs::remove_dir_all(&dir).ok();
}

/// The status file as JSON (Null until it exists).
fn status_json(path: &Path) -> serde_json::Value {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default()
}

/// GIVEN `estimator.thrust_channel = true` and a vehicle that streams the
/// vertical channel as an ArduCopter does (SERVO_OUTPUT_RAW, SYS_STATUS,
/// BATTERY_STATUS at the rates asked for, PARAM_VALUE on request) WHEN it
/// flies a calibration flight and a pick-up THEN the thrust channel decides
/// the payload within 4 s of flight, a fake ground station sees MASS_THR
/// near the truth and which channel decided, the status file counts the
/// vertical samples; WHEN the motor outputs stop while the IMU continues
/// THEN the status file says the channel is stale and the pilot is told.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn thrust_channel_streams_reach_the_estimator_and_their_loss_is_said() {
    let _one = SERIAL.lock().await;
    let dir = temp("thrust");
    let status = dir.join("status.json");
    let mut config = Config::load(None).unwrap();
    config.daemon.no_imu_s = 1.0;
    config.estimator.thrust_channel = true;
    let sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = format!("udpout:{}", sock.local_addr().unwrap());
    let mut h = Harness::start_with(
        config,
        LinkSpec::UdpIn(sock),
        addr,
        MavlinkVersion::V2,
        &dir.join("cal.json"),
        Some(status.clone()),
    )
    .await;
    h.heard().await;
    h.tx.send(GCS, &calibration_command(0.455, 191))
        .await
        .unwrap();
    let mut cal = with_thrust_channel(Scenario::paper(0.455, 51));
    cal.pitch = true;
    h.fly(&cal).await;
    h.until("the calibration", 30, |l| {
        texts(l).iter().any(|t| t.2.starts_with("Calibrated"))
    })
    .await;
    h.log.lock().unwrap().items.clear();

    let mut s = with_thrust_channel(Scenario::paper(0.455, 52).with_duration(60.0));
    s.pitch = true;
    s.payload = Some(STEP);
    h.fly(&s).await;
    h.until("MASS_THR", 30, |l| !values(l, "MASS_THR").is_empty())
        .await;
    {
        let l = h.log.lock().unwrap();
        let t = texts(&l);
        let warning = t
            .iter()
            .find(|t| t.2.starts_with("Payload +"))
            .unwrap_or_else(|| panic!("a payload warning: {t:?}"));
        assert!(
            warning.0 > STEP.at_s && warning.0 < STEP.at_s + 4.0,
            "warned within 4 s of the pick-up: {t:?}"
        );
        assert!(
            t.iter()
                .any(|t| t.2 == "Change decided by the thrust channel"),
            "{t:?}"
        );
        let thr = values(&l, "MASS_THR");
        assert!(thr.iter().all(|v| v.0 > STEP.at_s), "{thr:?}");
        let last = thr.last().unwrap().1;
        // within 4.3 % of the truth: the thrust channel's mass after a
        // pick-up errs by 1.9 to 2.6 % rms with a stated sd of 2.4 to 2.6 %
        // (docs/thrust.md, thrust_bench); this flight's reads 0.599 to
        // 0.603 kg (+3 to +3.6 %), 0.599 with the phase gate's rise limit
        // at 0.3 (before LAND NOW's first blocks after a step were let in)
        assert!((last - 0.582).abs() < 0.025, "MASS_THR {last}");
    }
    // the status file once both flights' samples are counted
    let flown = (cal.n + s.n) as u64;
    let st = status.clone();
    h.until("the status file's flight samples", 30, move |_| {
        status_json(&st)["samples"]["used"].as_u64() == Some(flown)
    })
    .await;
    let v = status_json(&status);
    let thr = &v["thrust_channel"];
    assert_eq!(thr["vertical_samples"].as_u64(), Some(flown), "{thr}");
    assert_eq!(thr["enabled"], true, "{thr}");
    assert_eq!(thr["stale"], false, "{thr}");
    // 25 Hz asked of a 50 Hz log over 2 flights of 65 s, with the ground
    let motors = thr["motor_records"].as_u64().unwrap();
    assert!((3000..3600).contains(&motors), "{thr}");
    assert!(thr["params"].as_u64().unwrap() >= 16, "{thr}");
    assert!(thr["battery_records"].as_u64().unwrap() > 0, "{thr}");
    // the climb rate streamed beside them (LOCAL_POSITION_NED) reaches
    // the thrust channel's samples
    assert!(thr["climb_records"].as_u64().unwrap() > 0, "{thr}");
    assert!(thr["climb_samples"].as_u64().unwrap() > 0, "{thr}");
    assert_eq!(v["last_change"]["channel"], "thrust", "{v}");

    // the motor outputs stop, the IMU continues
    let mut bare = Scenario::paper(0.455, 53).with_duration(60.0);
    bare.pitch = true;
    h.fly(&bare).await;
    let st = status.clone();
    h.until("the stale thrust channel", 30, move |l| {
        status_json(&st)["thrust_channel"]["stale"] == true
            && texts(l)
                .iter()
                .any(|t| t.2 == "Mass estimator: no thrust data")
    })
    .await;
    let report = h.stop().await;
    assert_eq!(report.queue_drops, 0, "{report:?}");
    std::fs::remove_dir_all(&dir).ok();
}
