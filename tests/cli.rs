//! The binary's contract (shared spec interface.md): exit codes, the mc
//! JSON layout, and the demo's alerts.

#[path = "support/daemon_log.rs"]
mod daemon_log;

use daemon_log::{DaemonLog, until_true};
use std::process::Command;

fn massest(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_massest"))
        .args(args)
        .env_remove("MASSEST__ALERTS__MAX_MASS_KG")
        .output()
        .expect("run massest")
}

#[test]
fn bad_usage_exits_2_with_a_message() {
    let out = massest(&["mc", "--runs", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--runs"));
    assert_eq!(massest(&["mc", "--no-such-flag"]).status.code(), Some(2));
    assert_eq!(massest(&["demo", "--speed", "-1"]).status.code(), Some(2));
    assert_eq!(massest(&["demo", "--speed", "0"]).status.code(), Some(2));
}

#[test]
fn unwritable_json_exits_1() {
    let out = massest(&["mc", "--runs", "1", "--json", "/nonexistent-dir/x.json"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent-dir/x.json"));
}

#[test]
fn mc_json_has_the_interface_layout() {
    let path = std::env::temp_dir().join(format!("massest-mc-{}.json", std::process::id()));
    let out = massest(&["mc", "--runs", "3", "--json", path.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    std::fs::remove_file(&path).ok();
    assert_eq!(v["runs"], 3);
    for m in ["iv", "ekf", "ls", "ivb", "iv_literal"] {
        for key in ["455", "510", "582"] {
            let s = &v["methods"][m]["lambda1"][key];
            assert!(
                s["mean"].is_f64() && s["sd"].is_f64() && s["rmse"].is_f64(),
                "{m} {key}: {s}"
            );
        }
        for pair in [
            "455->510", "455->582", "510->455", "510->582", "582->455", "582->510",
        ] {
            assert!(v["methods"][m]["mass"][pair]["rmse"].is_f64(), "{m} {pair}");
        }
    }
    let iv_mass = v["methods"]["iv"]["mass"]["455->510"]["mean"]
        .as_f64()
        .unwrap();
    assert!((iv_mass - 0.510).abs() < 0.03, "SI units (kg): {iv_mass}");
}

#[test]
fn demo_picks_up_the_payload_and_says_land_now() {
    let out = massest(&["demo"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let warn = text
        .lines()
        .position(|l| l.contains("WARNING") && l.contains("Payload +"));
    let land = text
        .lines()
        .position(|l| l.contains("CRITICAL") && l.contains("LAND NOW"));
    assert!(warn.is_some() && land.is_some(), "{text}");
    // message names, not ids; what the columns mean
    assert!(
        text.contains("asked for RAW_IMU at 200 Hz") && text.contains("RC_CHANNELS"),
        "{text}"
    );
    assert!(
        text.contains("DMASS     MASS minus the calibrated mass"),
        "{text}"
    );
    // the thrust channel, on for the simulated vehicle and said so: its
    // streams asked for, MASS_THR shown, the deciding channel named
    assert!(
        text.contains("thrust channel: on for this simulated vehicle")
            && text.contains("asked for SERVO_OUTPUT_RAW at 25 Hz")
            && text.contains("Change decided by the thrust channel"),
        "{text}"
    );
    let thr: Vec<f64> = text
        .lines()
        .filter_map(|l| l.split("MASS_THR ").nth(1))
        .filter_map(|v| v.split_whitespace().next()?.parse().ok())
        .collect();
    assert!(
        thr.last().is_some_and(|m| (m - 0.582).abs() < 0.02),
        "MASS_THR near the truth after the pick-up: {thr:?}\n{text}"
    );
    // nothing before the pick-up at 25 s
    for l in text
        .lines()
        .filter(|l| l.contains("WARNING") || l.contains("CRITICAL"))
    {
        let t: f64 = l.split_whitespace().next().unwrap().parse().unwrap();
        assert!(t > 25.0, "{l}");
    }
}

#[test]
fn run_rejects_bad_configuration_with_the_key_and_exit_2() {
    let out = massest(&["run", "--connect", "udp:nowhere"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--connect"));
    let out = Command::new(env!("CARGO_BIN_EXE_massest"))
        .args(["run"])
        .env("MASSEST__ALERTS__CONFIDENCE", "1.5")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("alerts.confidence"));
}

/// SIGTERM ends the daemon cleanly (exit 0): it says "stopping" and
/// "stopped" and its process ends (the bound, 30 s, is only the failure
/// case; the shutdown itself is the next event after the signal).
#[test]
fn run_ends_cleanly_on_sigterm() {
    let sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = sock.local_addr().unwrap().port();
    drop(sock);
    let status = std::env::temp_dir().join(format!("massest-sigterm-{}.json", std::process::id()));
    let (connect, status_s) = (
        format!("udpin:127.0.0.1:{port}"),
        status.display().to_string(),
    );
    let mut daemon = DaemonLog::start(
        &["run", "--connect", &connect, "--status-file", &status_s],
        &[],
    );
    // its session loop runs (and so listens for the signal) once it has
    // written its status file twice: each write renames a new file into place
    let inode = || {
        use std::os::unix::fs::MetadataExt;
        std::fs::metadata(&status).ok().map(|m| m.ino())
    };
    until_true("status file", || inode().is_some());
    let first = inode();
    until_true("second status file", || {
        inode().is_some_and(|i| Some(i) != first)
    });
    Command::new("kill")
        .args(["-TERM", &daemon.id().to_string()])
        .status()
        .unwrap();
    let code = daemon.ended();
    assert!(code.success(), "{code:?}: {}", daemon.text());
    assert!(daemon.text().contains("stopping"), "{}", daemon.text());
    assert!(daemon.text().contains("stopped"), "{}", daemon.text());
    std::fs::remove_file(&status).ok();
}

/// GIVEN a PX4 flight and an ArduPilot flight of different masses WHEN
/// they calibrate together and a batch of all three formats replays THEN
/// each file is recognised by content (whatever its name) and named.
#[test]
fn onboard_logs_calibrate_and_replay_in_a_mixed_batch() {
    let d = std::env::temp_dir().join(format!("massest-onboard-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let p = |n: &str| d.join(n).display().to_string();
    for (mass, seed, out, fmt) in [
        ("0.455", "1", "a.ulg", "ulog"),
        ("0.582", "2", "b.bin", "dataflash"),
        ("0.51", "3", "c.tlog", "tlog"),
        ("0.51", "4", "misnamed.tlog", "ulog"),
    ] {
        let o = massest(&[
            "simulate",
            "--mass",
            mass,
            "--seed",
            seed,
            "--axes",
            "both",
            "--duration",
            "40",
            "--out",
            &p(out),
            "--format",
            fmt,
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let cal = p("cal.json");
    let a = format!("{}:0.455", p("a.ulg"));
    let b = format!("{}:0.582", p("b.bin"));
    let o = massest(&["calibrate", "--flight", &a, "--flight", &b, "--out", &cal]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary = p("s.json");
    let o = massest(&[
        "replay",
        &p("c.tlog"),
        &p("misnamed.tlog"),
        &p("b.bin"),
        "--calibration",
        &cal,
        "--summary-json",
        &summary,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    let formats: Vec<&str> = (0..3).map(|i| v[i]["format"].as_str().unwrap()).collect();
    assert_eq!(formats, ["tlog", "ulog", "dataflash"]);
    for (i, mass) in [(0, 0.51), (1, 0.51), (2, 0.582)] {
        assert_eq!(v[i]["status"], "ok", "{}", v[i]["note"]);
        let (m, sd) = (
            v[i]["mass_kg"].as_f64().unwrap(),
            v[i]["mass_sd_kg"].as_f64().unwrap(),
        );
        assert!((m - mass).abs() < 4.0 * sd, "{i}: {m} +- {sd} vs {mass}");
    }
    assert!(
        v[1]["messages"]["by_type"]["sensor_combined"]
            .as_u64()
            .unwrap()
            > 0
    );
    assert_eq!(v[1]["messages"]["dropouts"], 0);
    std::fs::remove_dir_all(&d).ok();
}
