//! Change indication: a small committed simulated log (and the same flight
//! re-encoded by pymavlink as MAVLink 1) must replay to the committed
//! time series within tolerances. The output changes only on purpose:
//! regenerate with the commands in tests/data/README.md.

use std::path::Path;
use std::process::Command;

/// Replays a committed log with the golden calibration; `flag` names what
/// is written to the file whose text is returned (`--out` or `--summary-json`).
fn replay_to(log: &str, flag: &str, ext: &str) -> String {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let out =
        std::env::temp_dir().join(format!("massest-golden-{}-{log}.{ext}", std::process::id()));
    let status = Command::new(env!("CARGO_BIN_EXE_massest"))
        .arg("replay")
        .arg(data.join(log))
        .arg("--calibration")
        .arg(data.join("golden_calibration.json"))
        .arg(flag)
        .arg(&out)
        .env_remove("MASSEST__CALIBRATION__PATH")
        .output()
        .expect("run massest");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let text = std::fs::read_to_string(&out).unwrap();
    std::fs::remove_file(&out).ok();
    text
}

fn replay_csv(log: &str) -> String {
    replay_to(log, "--out", "csv")
}

/// Rows without the file column, numbers parsed.
fn rows(csv: &str) -> Vec<Vec<String>> {
    csv.lines()
        .map(|l| l.split(',').skip(1).map(str::to_string).collect())
        .collect()
}

fn compare(got: &str, expected: &str) {
    let (g, e) = (rows(got), rows(expected));
    assert_eq!(g.len(), e.len(), "row count");
    assert_eq!(g[0], e[0], "header");
    for (gr, er) in g.iter().zip(&e).skip(1) {
        for ((gv, ev), name) in gr.iter().zip(er).zip(&e[0]) {
            match (gv.parse::<f64>(), ev.parse::<f64>()) {
                (Ok(a), Ok(b)) => assert!(
                    (a - b).abs() <= 1e-6 + 1e-6 * b.abs(),
                    "{name}: {a} vs {b} at t = {}",
                    gr[0]
                ),
                _ => assert_eq!(gv, ev, "{name} at t = {}", gr[0]),
            }
        }
    }
}

#[test]
fn golden_replay_matches_the_committed_time_series() {
    let expected = include_str!("data/golden_expected.csv");
    compare(&replay_csv("golden.tlog"), expected);
    assert!(
        expected.contains("Payload +"),
        "the golden flight's payload is reported"
    );
}

#[test]
fn pymavlink_written_log_replays_identically() {
    compare(
        &replay_csv("golden_pymavlink.tlog"),
        include_str!("data/golden_expected.csv"),
    );
}

/// The summary of the golden flight: two segments split at the pick-up,
/// one change dated at it and decided after it, and the headline mass the
/// same number as its method's estimate and the last segment's.
#[test]
fn summary_names_segments_and_the_change() {
    let s: serde_json::Value =
        serde_json::from_str(&replay_to("golden.tlog", "--summary-json", "json")).unwrap();
    let truth: serde_json::Value =
        serde_json::from_str(include_str!("data/golden.tlog.json")).unwrap();
    let at = truth["payload"]["at_log_s"].as_f64().unwrap();
    assert_eq!(s["format"], "tlog");
    let segs = s["segments"].as_array().unwrap();
    let changes = s["changes"].as_array().unwrap();
    assert_eq!(segs.len(), 2, "{segs:?}");
    assert_eq!(changes.len(), 1, "{changes:?}");
    let c = &changes[0];
    let t = c["t_s"].as_f64().unwrap();
    assert!((t - at).abs() <= 3.0, "change at {t}, pick-up at {at}");
    assert!(c["detected_t_s"].as_f64().unwrap() > t);
    assert_eq!(segs[1]["t_start_s"], c["t_s"]);
    let method = s["method"].as_str().unwrap();
    assert_eq!(s["mass_kg"], s["estimates"][method]["mass_kg"]);
    assert_eq!(s["mass_kg"], segs[1]["mass_kg"]);
    assert_eq!(s["mass_sd_kg"], segs[1]["mass_sd_kg"]);
}
