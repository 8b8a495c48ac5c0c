//! The bad-input corpus (tests/support/corpus.rs), every case both ways: replayed as
//! a tlog, and sent as UDP datagrams to a running daemon. For every case:
//! no panic, no payload or land-now alert from the bad data, the rejects
//! counted by reason, and the good data after the bad used again.

mod support;

use massest::calibrate_logs::calibrate;
use massest::calibration::Calibration;
use massest::config::Config;
use massest::daemon::{DaemonOptions, link::LinkSpec, run};
use massest::logs::simulated::write_flight;
use massest::mavlink::flight_log::LogOptions;
use massest::replay::{FileStatus, Summary, replay};
use massest::settings;
use massest::sim::{Scenario, simulate};
use std::time::Duration;
use support::corpus::{Case, cases, tlog};

fn calibration() -> Calibration {
    let mut s = Scenario::paper(0.455, 77);
    s.pitch = true;
    let f = simulate(&s);
    let mut log = Vec::new();
    write_flight(&mut log, &s, &f, &LogOptions::default()).unwrap();
    let d = settings::defaults();
    let cfg = settings::calibrate(&d, None);
    calibrate(
        vec![("ref".into(), 0.455, &log[..])],
        &cfg,
        &settings::driver(&d),
        0,
    )
    .unwrap()
}

fn replay_case(c: &Case, cal: &Calibration) -> Summary {
    let cfg = settings::replay(&settings::defaults());
    replay(&tlog(c)[..], c.name, &cfg, Some(cal), |_| {}).unwrap()
}

/// The counter each case must move (0 = no counter: the case must just pass).
fn expected(s: &Summary, name: &str) -> bool {
    let r = |k: &str| s.samples.rejected[k];
    let m = &s.messages;
    match name {
        "clean" | "mixed_v1_v2" | "datagrams" => m.corrupt == 0,
        "cut_record" | "garbage" | "bad_crc" | "bad_length" | "unknown_incompat_flags" => {
            m.corrupt >= 1
        }
        "unknown_id" => m.unknown_id == 1 && m.corrupt == 0,
        "imu_saturation" => r("saturated") > 100,
        "nan_inf" => r("nan") > 10,
        "time_backwards" => r("backwards") > 10,
        "time_jump" => r("gap") >= 1,
        "time_boot_ms_wrap" => r("clock_restart") >= 1,
        "duplicates" => r("duplicate") > 100,
        "second_system" => r("other_system") > 1000,
        "gap_5s" => r("gap") >= 1,
        "flood" => m.read > 60_000,
        other => panic!("no expectation for case {other}"),
    }
}

#[test]
fn every_case_replayed_as_a_tlog() {
    let cal = calibration();
    for c in cases(5) {
        let s = replay_case(&c, &cal);
        let bad: Vec<_> = s
            .alerts
            .iter()
            .filter(|a| a.text.starts_with("Payload") || a.text.starts_with("LAND"))
            .collect();
        assert!(bad.is_empty(), "{}: alerts from bad data: {bad:?}", c.name);
        assert!(
            expected(&s, c.name),
            "{}: counters {:?} {:?}",
            c.name,
            s.messages.corrupt,
            s.samples
        );
        // the good data after the bad is used again: an estimate at the end, near the truth
        assert_eq!(s.status, FileStatus::Ok, "{}: {}", c.name, s.note);
        let (m, sd) = (s.mass_kg.unwrap(), s.mass_sd_kg.unwrap());
        assert!((m - 0.455).abs() < 4.0 * sd, "{}: {m} +- {sd}", c.name);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_case_sent_as_datagrams_to_the_daemon() {
    let cal = calibration();
    let dir = std::env::temp_dir().join(format!("massest-corpus-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cal_path = dir.join("calibration.json");
    cal.save(&cal_path).unwrap();
    for c in cases(5) {
        let status = dir.join(format!("{}.json", c.name));
        let sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        let addr = sock.local_addr().unwrap();
        let (stop, rx) = tokio::sync::oneshot::channel::<()>();
        let mut config = Config::load(None).unwrap();
        // sent at about 40x real time: the link is read as often in log time
        config.daemon.udp_drain_ms = 2;
        let opts = DaemonOptions {
            config,
            link: LinkSpec::UdpIn(sock),
            status_file: Some(status.clone()),
            calibration_path: Some(cal_path.clone()),
            notify_systemd: false,
        };
        let daemon = tokio::spawn(run(opts, async move {
            let _ = rx.await;
        }));
        let out = tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap();
        // a 40 s log at about 40x real time
        let per_ms = (c.datagrams.len() / 1000).max(1);
        for chunk in c.datagrams.chunks(per_ms) {
            for d in chunk {
                let _ = out.send_to(d, addr).await;
            }
            // pacing a real sender, not a synchronisation: a UDP link has no
            // flow control, so what this test is about (bad data as a link
            // delivers it) includes the rate; at ~40x real time the socket
            // buffer never overflows. Nothing waits on it: the assertions
            // read the daemon's own report and status after it stopped.
            tokio::time::sleep(Duration::from_millis(1)).await;
        }
        let _ = stop.send(());
        let report = daemon.await.expect("no panic").expect("daemon ran");
        let st: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&status).unwrap()).unwrap();
        assert_eq!(st["alerts"], 0, "{}: an alert from bad data: {st}", c.name);
        assert!(report.messages > 1000, "{}: {report:?}", c.name);
        // the status file counts frames as a replay summary counts a
        // tlog's records: `read` is the sum over `by_type`
        let m = &st["messages"];
        let by_type: u64 = m["by_type"]
            .as_object()
            .expect("messages.by_type")
            .values()
            .map(|v| v.as_u64().unwrap())
            .sum();
        assert_eq!(m["read"].as_u64(), Some(by_type), "{}: {m}", c.name);
        assert_eq!(m["read"].as_u64(), Some(report.messages), "{}", c.name);
        assert!(
            m["by_type"]["HEARTBEAT"].as_u64() > Some(10),
            "{}: {m}",
            c.name
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
