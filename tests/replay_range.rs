//! `massest replay --from S --to S`: a part of a log replayed, the IMU
//! samples outside it dropped before the gate (counted as
//! `outside_range`), the summary saying which part (`range`); bad ranges
//! are usage errors (exit 2).

use massest::logs::simulated::write_flight;
use massest::logs::simulated::{write_dataflash, write_ulog};
use massest::mavlink::flight_log::LogOptions;
use massest::replay::{LogRange, ReplayConfig, Summary, replay};
use massest::settings;
use massest::sim::{Scenario, simulate};
use std::process::Command;

fn logs() -> Vec<(&'static str, Vec<u8>)> {
    let mut s = Scenario::paper(0.455, 3).with_duration(40.0);
    s.pitch = true;
    let f = simulate(&s);
    let o = LogOptions::default();
    let (mut t, mut u, mut d) = (Vec::new(), Vec::new(), Vec::new());
    write_flight(&mut t, &s, &f, &o).unwrap();
    write_ulog(&mut u, &s, &f, &o).unwrap();
    write_dataflash(&mut d, &s, &f, &o).unwrap();
    vec![("tlog", t), ("ulog", u), ("dataflash", d)]
}

fn run(bytes: &[u8], range: Option<LogRange>) -> Summary {
    let mut cfg: ReplayConfig = settings::replay(&settings::defaults());
    cfg.reader.range = range;
    replay(bytes, "range", &cfg, None, |_| {}).unwrap()
}

/// GIVEN a 40 s flight in each format WHEN 12 s to 30 s of it is replayed
/// THEN every segment lies in that part, the samples outside are counted,
/// and the summary names the part; a range over the whole log changes
/// nothing but that.
#[test]
fn a_range_replays_only_its_part_of_the_log() {
    for (fmt, bytes) in logs() {
        let full = run(&bytes, None);
        assert!(full.range.is_none());
        assert_eq!(full.samples.rejected["outside_range"], 0, "{fmt}");
        let r = LogRange {
            from_s: 12.0,
            to_s: Some(30.0),
        };
        let part = run(&bytes, Some(r));
        assert_eq!(part.range, Some(r), "{fmt}");
        assert!(!part.segments.is_empty(), "{fmt}: {}", part.note);
        for s in &part.segments {
            assert!(s.t_start_s >= 12.0 && s.t_end_s < 30.0, "{fmt}: {s:?}");
        }
        let outside = part.samples.rejected["outside_range"];
        assert!(outside > 0, "{fmt}");
        assert!(part.samples.used < full.samples.used, "{fmt}");
        // the records are all read and counted: only samples are dropped
        assert_eq!(part.messages, full.messages, "{fmt}");
        let mut whole = run(
            &bytes,
            Some(LogRange {
                from_s: 0.0,
                to_s: Some(1e6),
            }),
        );
        assert!(whole.range.is_some());
        whole.range = None;
        assert_eq!(whole, full, "{fmt}");
        // a range past the end: nothing, and why
        let past = run(
            &bytes,
            Some(LogRange {
                from_s: 1e6,
                to_s: None,
            }),
        );
        assert_eq!(past.status, massest::replay::FileStatus::NoImu, "{fmt}");
        assert!(past.note.contains("range"), "{fmt}: {}", past.note);
        assert!(past.alerts.is_empty(), "{fmt}");
    }
}

/// GIVEN a log WHEN `--from` is not before `--to`, or a time is negative
/// THEN exit 2 with the flag named; a good range shows in the summary JSON.
#[test]
fn bad_ranges_are_usage_errors_and_a_good_one_is_in_the_summary() {
    let dir = std::env::temp_dir().join(format!("massest-range-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("f.tlog");
    std::fs::write(&log, &logs()[0].1).unwrap();
    let massest = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_massest"))
            .arg("replay")
            .arg(&log)
            .args(args)
            .output()
            .unwrap()
    };
    for (args, flag) in [
        (&["--from", "20", "--to", "10"][..], "--from"),
        (&["--from", "10", "--to", "10"][..], "--from"),
        (&["--from", "-1"][..], "--from"),
        (&["--to", "-5"][..], "--to"),
    ] {
        let o = massest(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(flag), "{args:?}: {err}");
    }
    let json = dir.join("s.json");
    let o = massest(&[
        "--from",
        "5",
        "--to",
        "25.5",
        "--summary-json",
        json.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(s["range"]["from_s"], 5.0);
    assert_eq!(s["range"]["to_s"], 25.5);
    std::fs::remove_dir_all(&dir).ok();
}
