//! A newcomer's mistakes at the command line (issue 10), each answered in
//! words with the right exit status, and nothing overwritten.

#[path = "support/daemon_log.rs"]
mod daemon_log;

use daemon_log::DaemonLog;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn massest(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_massest"))
        .args(args)
        .env_remove("MASSEST__ALERTS__MAX_MASS_KG")
        .output()
        .expect("run massest")
}

fn err(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("massest-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn simulate(out: &Path, extra: &[&str]) {
    let mut args = vec!["simulate", "--mass", "0.455", "--out"];
    args.push(out.to_str().unwrap());
    if !extra.contains(&"--duration") {
        args.extend(["--duration", "30"]);
    }
    args.extend_from_slice(extra);
    let o = massest(&args);
    assert!(o.status.success(), "{}", err(&o));
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A 455 g reference flight in `d` and its calibration: (log, calibration).
fn calibrated(d: &Path) -> (String, String) {
    let (log, cal) = (d.join("ref.tlog"), d.join("cal.json"));
    simulate(&log, &[]);
    let flight = format!("{}:0.455", s(&log));
    let o = massest(&["calibrate", "--flight", &flight, "--out", s(&cal)]);
    assert!(o.status.success(), "{}", err(&o));
    (s(&log).to_string(), s(&cal).to_string())
}

/// GIVEN a log WHEN replay is told to write its output over it THEN exit
/// 2, the input named, the log untouched.
#[test]
fn replay_never_writes_over_an_input() {
    let d = dir("over");
    let log = d.join("copy.tlog");
    simulate(&log, &[]);
    let before = std::fs::read(&log).unwrap();
    for flag in ["--out", "--plot", "--summary-json"] {
        let o = massest(&["replay", s(&log), flag, s(&log)]);
        assert_eq!(o.status.code(), Some(2), "{flag}: {}", err(&o));
        assert!(err(&o).contains("one of the input logs"), "{}", err(&o));
    }
    // the same file under another spelling
    let other = format!("{}/./copy.tlog", d.display());
    assert_eq!(
        massest(&["replay", s(&log), "--out", &other]).status.code(),
        Some(2)
    );
    assert_eq!(std::fs::read(&log).unwrap(), before);
    std::fs::remove_dir_all(&d).ok();
}

/// `--out -` and `--format` alone write the time series to standard
/// output (the report goes to standard error); no file named `-`.
#[test]
fn replay_time_series_to_standard_output() {
    let d = dir("stdout");
    let log = d.join("f.tlog");
    simulate(&log, &[]);
    let o = Command::new(env!("CARGO_BIN_EXE_massest"))
        .current_dir(&d)
        .args(["replay", s(&log), "--out", "-"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", err(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.starts_with("file,t_s,mass_kg"), "{out}");
    assert!(
        err(&o).contains("no_calibration"),
        "the report: {}",
        err(&o)
    );
    assert!(!d.join("-").exists());
    let o = massest(&["replay", s(&log), "--format", "jsonl"]);
    let first = String::from_utf8_lossy(&o.stdout)
        .lines()
        .next()
        .unwrap_or("")
        .to_string();
    assert!(
        serde_json::from_str::<serde_json::Value>(&first).is_ok(),
        "{first}"
    );
    std::fs::remove_dir_all(&d).ok();
}

/// GIVEN files that are not logs, a missing one and a good one WHEN
/// replayed together THEN each is reported (not_a_log with the byte count,
/// error for the missing one, the good one estimated) and the exit is 1.
#[test]
fn replay_reports_every_file_and_fails_on_non_logs() {
    let d = dir("notalog");
    let good = d.join("good.tlog");
    simulate(&good, &[]);
    let empty = d.join("empty.tlog");
    std::fs::write(&empty, b"").unwrap();
    let text = d.join("notes.tlog");
    std::fs::write(&text, b"this is not a flight log\n").unwrap();
    let missing = d.join("missing.tlog");
    let summary = d.join("summary.json");
    let o = massest(&[
        "replay",
        s(&empty),
        s(&text),
        s(&missing),
        s(&good),
        "--summary-json",
        s(&summary),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", err(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    let status: Vec<&str> = (0..4).map(|i| v[i]["status"].as_str().unwrap()).collect();
    assert_eq!(
        status,
        ["not_a_log", "not_a_log", "error", "no_calibration"]
    );
    assert_eq!(
        v[0]["note"],
        "not a log: no MAVLink frame, ULog header or DataFlash FMT record in 0 bytes"
    );
    assert_eq!(
        v[1]["note"],
        "not a log: no MAVLink frame, ULog header or DataFlash FMT record in 25 bytes"
    );
    assert!(v[2]["note"].as_str().unwrap().contains("missing.tlog"));
    assert!(
        err(&o).contains("3 of 4 file(s) could not be replayed"),
        "{}",
        err(&o)
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn mc_rejects_a_rate_out_of_range() {
    for rate in ["0", "5", "-200"] {
        let o = massest(&["mc", "--runs", "2", "--rate", rate]);
        assert_eq!(o.status.code(), Some(2), "{rate}: {}", err(&o));
        assert!(
            err(&o).contains("--rate") && err(&o).contains("[20, 2000] Hz"),
            "{}",
            err(&o)
        );
    }
}

/// Negative values are values: the range error, not clap's "unexpected argument".
#[test]
fn negative_values_get_the_range_error() {
    let o = massest(&["simulate", "--mass", "-1", "--out", "/tmp/x.tlog"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        err(&o).contains("--mass") && !err(&o).contains("unexpected argument"),
        "{}",
        err(&o)
    );
    let o = massest(&["mc", "--runs", "1", "--drag-exponent", "-0.5"]);
    assert!(o.status.success(), "{}", err(&o));
}

/// The same flight twice, or a flight spec without a mass, is refused.
#[test]
fn calibrate_refuses_the_same_flight_twice_and_a_missing_mass() {
    let d = dir("twice");
    let a = d.join("a.tlog");
    simulate(&a, &[]);
    let b = d.join("b.tlog");
    std::fs::copy(&a, &b).unwrap();
    for second in [&a, &b] {
        let o = massest(&[
            "calibrate",
            "--flight",
            &format!("{}:0.455", s(&a)),
            "--flight",
            &format!("{}:0.455", s(second)),
            "--out",
            s(&d.join("c.json")),
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", err(&o));
        assert!(err(&o).contains("the same log as"), "{}", err(&o));
    }
    let o = massest(&["calibrate", "--flight", "ref.tlog:"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        err(&o).contains("the mass is missing") && err(&o).contains("ref.tlog:0.455"),
        "{}",
        err(&o)
    );
    std::fs::remove_dir_all(&d).ok();
}

/// A calibration flight whose mass changes is refused, naming the time;
/// masses too close to fit the exponent get advice; a default exponent
/// says it is the default.
#[test]
fn calibrate_says_what_is_wrong_with_the_flights() {
    let d = dir("cal");
    let pick = d.join("pick.tlog");
    simulate(
        &pick,
        &[
            "--duration",
            "60",
            "--payload-at",
            "30",
            "--payload-kg",
            "0.127",
        ],
    );
    let out = s(&d.join("c.json")).to_string();
    let o = massest(&[
        "calibrate",
        "--flight",
        &format!("{}:0.455", s(&pick)),
        "--out",
        &out,
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", err(&o));
    assert!(err(&o).contains("the mass changes at"), "{}", err(&o));
    // the change is at 30 s of flight, 35 s of the log (5 s on the ground first)
    let t: f64 = err(&o)
        .split("changes at ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((t - 35.0).abs() <= 3.0, "{t}");

    let a = d.join("a.tlog");
    simulate(&a, &[]);
    let b = d.join("b.tlog");
    let o = massest(&[
        "simulate",
        "--mass",
        "0.456",
        "--duration",
        "30",
        "--seed",
        "2",
        "--out",
        s(&b),
    ]);
    assert!(o.status.success());
    let o = massest(&[
        "calibrate",
        "--flight",
        &format!("{}:0.455", s(&a)),
        "--flight",
        &format!("{}:0.456", s(&b)),
        "--out",
        &out,
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        err(&o).contains("too close") && err(&o).contains("--drag-exponent"),
        "{}",
        err(&o)
    );

    let o = massest(&[
        "calibrate",
        "--flight",
        &format!("{}:0.455", s(&a)),
        "--out",
        &out,
    ]);
    assert!(o.status.success(), "{}", err(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("(default"), "{text}");
    std::fs::remove_dir_all(&d).ok();
}

/// An OS error is said once, not once per layer.
#[test]
fn each_error_is_printed_once() {
    let d = dir("once");
    let a = d.join("a.tlog");
    simulate(&a, &[]);
    let o = massest(&[
        "calibrate",
        "--flight",
        &format!("{}:0.455", s(&a)),
        "--out",
        "/nonexistent-dir/c.json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(
        err(&o).matches("No such file or directory").count(),
        1,
        "{}",
        err(&o)
    );
    let o = massest(&[
        "replay",
        s(&a),
        "--calibration",
        "/nonexistent-dir/cal.json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(
        err(&o).matches("No such file or directory").count(),
        1,
        "{}",
        err(&o)
    );
    std::fs::remove_dir_all(&d).ok();
}

/// A calibration file that exists but is not usable stops the daemon at
/// start (exit 2, the file named); a missing one is the first boot.
#[test]
fn run_stops_on_an_unusable_calibration() {
    let d = dir("runcal");
    let bad = d.join("bad.json");
    std::fs::write(&bad, b"{\"not\": \"a calibration\"}").unwrap();
    let o = massest(&[
        "run",
        "--connect",
        "udpin:127.0.0.1:0",
        "--calibration",
        s(&bad),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(
        err(&o).contains("bad.json") && err(&o).contains("not a massest calibration"),
        "{}",
        err(&o)
    );
    std::fs::remove_dir_all(&d).ok();
}

/// An enumeration key with a wrong value lists the values.
#[test]
fn enum_errors_list_the_values() {
    let o = Command::new(env!("CARGO_BIN_EXE_massest"))
        .args(["replay", "x.tlog"])
        .env("MASSEST__ALERTS__LAND_ACTION", "explode")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        err(&o).contains("alerts.land_action must be \"none\" or \"land\", not \"explode\""),
        "{}",
        err(&o)
    );
}

/// The daemon says what it read and what it waits for, in plain text (no
/// colour codes into a pipe), and a missing calibration is the first boot.
#[test]
fn the_daemon_says_what_it_is_doing() {
    let d = dir("says");
    let cal = d.join("none-yet.json");
    let run = [
        "run",
        "--connect",
        "udpin:127.0.0.1:0",
        "--calibration",
        s(&cal),
    ];
    // the three lines it says before any vehicle is heard
    let said = [
        "configuration: the embedded defaults",
        "no calibration yet: running uncalibrated",
        "waiting for a vehicle heartbeat",
    ];
    let mut daemon = DaemonLog::start(&run, &[]);
    daemon.until("its start-up lines", |t| said.iter().all(|l| t.contains(l)));
    let text = daemon.kill();
    assert!(
        text.contains("configuration: the embedded defaults"),
        "{text}"
    );
    assert!(
        text.contains("no calibration yet: running uncalibrated"),
        "{text}"
    );
    assert!(text.contains("waiting for a vehicle heartbeat"), "{text}");
    assert!(!text.contains('\u{1b}'), "ANSI codes in a pipe: {text:?}");
    std::fs::remove_dir_all(&d).ok();
}

/// The summary marks the biased reference methods and says "heavier than
/// calibrated"; its top-level mass is the named method's.
#[test]
fn the_summary_reads_right() {
    let d = dir("summary");
    let p = |n: &str| d.join(n).display().to_string();
    let (_, cal) = calibrated(&d);
    let o = massest(&[
        "simulate",
        "--mass",
        "0.510",
        "--duration",
        "30",
        "--seed",
        "3",
        "--out",
        &p("heavy.tlog"),
    ]);
    assert!(o.status.success());
    let o = massest(&[
        "replay",
        &p("heavy.tlog"),
        "--calibration",
        &cal,
        "--summary-json",
        &p("s.json"),
    ]);
    assert!(o.status.success(), "{}", err(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("kg heavier than calibrated"));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p("s.json")).unwrap()).unwrap();
    assert!(
        v["estimates"]["ls"]["caveat"]
            .as_str()
            .unwrap()
            .contains("biased")
    );
    assert!(v["estimates"]["ivb"].get("caveat").is_none());
    assert_eq!(
        v["mass_kg"],
        v["estimates"][v["method"].as_str().unwrap()]["mass_kg"]
    );
    std::fs::remove_dir_all(&d).ok();
}

/// A calibration with a negative lambda is named in words, not dumped.
#[test]
fn a_bad_calibration_is_described_in_words() {
    let d = dir("neglambda");
    let p = |n: &str| d.join(n).display().to_string();
    let (log, cal) = calibrated(&d);
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&cal).unwrap()).unwrap();
    v["axes"]["roll"]["law"]["lambda_ref"] = serde_json::json!(-0.35);
    std::fs::write(p("neg.json"), v.to_string()).unwrap();
    let o = massest(&["replay", &log, "--calibration", &p("neg.json")]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        err(&o).contains("lambda -0.35 N s/m") && !err(&o).contains("DragLaw {"),
        "{}",
        err(&o)
    );
    std::fs::remove_dir_all(&d).ok();
}

/// A refused TCP connection is said once.
#[test]
fn a_refused_link_is_said_once() {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let o = massest(&["run", "--connect", &format!("tcpout:127.0.0.1:{port}")]);
    assert_eq!(o.status.code(), Some(1), "{}", err(&o));
    let last = err(&o).lines().last().unwrap_or("").to_string();
    assert!(last.starts_with("massest: link tcpout:"), "{last}");
    assert_eq!(last.matches("refused").count(), 1, "{last}");
}

/// An unwritable status file is warned about once, not every second:
/// counted after the first counters line (log_interval_s = 5 s), by when
/// the daemon has tried to write the file (once a second) at least five
/// times.
#[test]
fn an_unwritable_status_file_is_warned_once() {
    let run = [
        "run",
        "--connect",
        "udpin:127.0.0.1:0",
        "--status-file",
        "/nonexistent-dir/status.json",
    ];
    let mut daemon = DaemonLog::start(&run, &[("MASSEST__DAEMON__LOG_INTERVAL_S", "5")]);
    daemon.until("the first counters line", |t| t.contains("counters"));
    let text = daemon.kill();
    assert_eq!(
        text.matches("/nonexistent-dir/status.json").count(),
        1,
        "{text}"
    );
}
