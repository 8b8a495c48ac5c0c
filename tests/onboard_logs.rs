//! Onboard logs end to end: the four real PX4 logs of the shared data read
//! exactly as pyulog reads them (and nothing estimated from them); the same
//! simulated flight as a tlog, a ULog and a DataFlash log calibrates and
//! replays to the same numbers; every damage case of the onboard-log issue
//! (truncation, a corrupt FMT, an unknown id, a dropout, a sample-time
//! jump) read without a panic, counted, and raising no alert.

use massest::calibration::Calibration;
use massest::logs::LogFormat;
use massest::logs::simulated::write_flight;
use massest::logs::simulated::{write_dataflash, write_ulog, write_ulog_in_order};
use massest::logs::ulog::writer::FieldOrder;
use massest::mavlink::flight_log::LogOptions;
use massest::replay::{FileStatus, ReplayConfig, Summary, replay};
use massest::settings;
use massest::sim::{PayloadStep, Scenario, simulate};
use std::path::PathBuf;

mod support;
use support::onboard_corpus::{Onboard, clean_log, onboard_cases};

#[derive(Clone, Copy, Debug, PartialEq)]
enum Fmt {
    Tlog,
    Ulog,
    DataFlash,
}

const ALL: [Fmt; 3] = [Fmt::Tlog, Fmt::Ulog, Fmt::DataFlash];

fn log(fmt: Fmt, mass: f64, seed: u64, duration: f64, payload: Option<PayloadStep>) -> Vec<u8> {
    let mut s = Scenario::paper(mass, seed).with_duration(duration);
    s.pitch = true;
    s.payload = payload;
    let f = simulate(&s);
    let mut out = Vec::new();
    let o = LogOptions::default();
    match fmt {
        Fmt::Tlog => write_flight(&mut out, &s, &f, &o),
        Fmt::Ulog => write_ulog(&mut out, &s, &f, &o),
        Fmt::DataFlash => write_dataflash(&mut out, &s, &f, &o),
    }
    .unwrap();
    out
}

fn replay_cfg() -> ReplayConfig {
    settings::replay(&settings::defaults())
}

fn run(bytes: &[u8], cal: Option<&Calibration>) -> Summary {
    replay(bytes, "test", &replay_cfg(), cal, |_| {}).unwrap()
}

fn calibrate(bytes: &[u8], mass: f64) -> Calibration {
    let d = settings::defaults();
    massest::calibrate_logs::calibrate(
        vec![("ref".to_string(), mass, bytes)],
        &settings::calibrate(&d, None),
        &settings::driver(&d),
        0,
    )
    .unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn real_ulogs_are_read_as_pyulog_reads_them_and_nothing_is_estimated() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/real-ulog");
    // the shared data is part of the test: missing, it is a failure, not a skip
    let counts = std::fs::read_to_string(dir.join("pyulog_counts.json"))
        .unwrap_or_else(|e| panic!("{}: {e} (the shared data must be there)", dir.display()));
    let expected: serde_json::Value = serde_json::from_str(&counts).unwrap();
    let cal = calibrate(&log(Fmt::Tlog, 0.455, 1, 30.0, None), 0.455);
    let mut checked = 0;
    for (name, exp) in expected.as_object().unwrap() {
        let path = dir.join(name);
        let file = std::fs::File::open(&path)
            .unwrap_or_else(|e| panic!("{}: {e} (the shared data must be there)", path.display()));
        let s = replay(
            std::io::BufReader::new(file),
            name,
            &replay_cfg(),
            Some(&cal),
            |_| {},
        )
        .unwrap();
        assert_eq!(s.format, Some(LogFormat::Ulog), "{name}");
        let topics: std::collections::BTreeMap<String, u64> =
            serde_json::from_value(exp["topics"].clone()).unwrap();
        assert_eq!(s.messages.by_type, topics, "{name}");
        assert_eq!(s.messages.read, topics.values().sum::<u64>(), "{name}");
        assert_eq!(
            s.messages.dropouts,
            exp["dropouts"].as_u64().unwrap(),
            "{name}"
        );
        assert_eq!(s.messages.corrupt, 0, "{name}");
        let d = s.messages.duration_s.unwrap();
        assert!(
            (d - exp["duration_s"].as_f64().unwrap()).abs() < 0.001,
            "{name}: {d}"
        );
        // bench and SITL logs, no manual flight: nothing estimated, no alert, and why
        assert_ne!(s.status, FileStatus::Ok, "{name}");
        assert!(s.mass_kg.is_none() && s.segments.is_empty(), "{name}");
        assert!(s.alerts.is_empty() && s.changes.is_empty(), "{name}");
        assert!(s.note.contains("nothing estimated"), "{name}: {}", s.note);
        checked += 1;
    }
    assert_eq!(checked, 4);
    // the bench log never armed, and says so
    let f = std::fs::File::open(dir.join("sample.ulg")).unwrap();
    let s = replay(f, "sample.ulg", &replay_cfg(), None, |_| {}).unwrap();
    assert_eq!(s.status, FileStatus::NoFlight);
    assert!(s.note.starts_with("disarmed throughout"), "{}", s.note);
    let r = s.imu_rate_hz.unwrap();
    assert!((r - 248.0).abs() < 5.0, "sensor_combined at {r} Hz");
}

/// GIVEN the same simulated flight as a tlog, a ULog and a DataFlash log
/// WHEN each calibrates, and each replays a payload flight THEN all agree
/// with the tlog within 0.1 %.
#[test]
fn the_same_flight_in_three_formats_gives_the_same_estimates() {
    let payload = Some(PayloadStep {
        at_s: 30.0,
        kg: 0.1,
    });
    let cals: Vec<Calibration> = ALL
        .iter()
        .map(|f| calibrate(&log(*f, 0.455, 1, 55.0, None), 0.455))
        .collect();
    let lambda = |c: &Calibration| c.axes["roll"].lambda_ns_m;
    for c in &cals[1..] {
        assert!(
            rel(lambda(c), lambda(&cals[0])) < 1e-3,
            "{} {}",
            lambda(c),
            lambda(&cals[0])
        );
    }
    let runs: Vec<Summary> = ALL
        .iter()
        .map(|f| run(&log(*f, 0.51, 2, 55.0, payload), Some(&cals[0])))
        .collect();
    let t = &runs[0];
    assert_eq!(t.status, FileStatus::Ok, "{}", t.note);
    assert_eq!(t.changes.len(), 1);
    for (f, s) in ALL.iter().zip(&runs).skip(1) {
        assert_eq!(s.status, FileStatus::Ok, "{f:?}: {}", s.note);
        assert_eq!(
            s.format,
            Some(if *f == Fmt::Ulog {
                LogFormat::Ulog
            } else {
                LogFormat::DataFlash
            })
        );
        assert!(rel(s.mass_kg.unwrap(), t.mass_kg.unwrap()) < 1e-3, "{f:?}");
        assert!(
            rel(s.mass_sd_kg.unwrap(), t.mass_sd_kg.unwrap()) < 1e-3,
            "{f:?}"
        );
        assert_eq!(s.samples.used, t.samples.used, "{f:?}");
        assert_eq!(s.changes.len(), 1, "{f:?}");
        let (c, tc) = (&s.changes[0], &t.changes[0]);
        assert!(
            (c.t_s - tc.t_s).abs() < 0.01,
            "{f:?}: change at {} vs {}",
            c.t_s,
            tc.t_s
        );
        assert!(
            rel(c.delta_kg.unwrap(), tc.delta_kg.unwrap()) < 1e-3,
            "{f:?}"
        );
        let texts = |s: &Summary| s.alerts.iter().map(|a| a.text.clone()).collect::<Vec<_>>();
        assert_eq!(texts(s), texts(t), "{f:?}");
    }
    // what an autopilot logs: PX4's topics, ArduPilot's messages
    let u = &runs[1].messages.by_type;
    assert_eq!(u["sensor_combined"], runs[0].messages.by_type["RAW_IMU"]);
    assert_eq!(u["input_rc"], runs[0].messages.by_type["RC_CHANNELS"]);
    for topic in [
        "vehicle_status",
        "vehicle_land_detected",
        "manual_control_setpoint",
        "vehicle_attitude_setpoint",
    ] {
        assert!(u[topic] > 0, "{topic}");
    }
    let d = &runs[2].messages.by_type;
    assert_eq!(d["IMU"], runs[0].messages.by_type["RAW_IMU"]);
    assert_eq!(d["RCIN"], d["ATT"]);
    assert_eq!((d["EV"], d["ARM"], d["MODE"]), (2, 2, 1));
}

/// Every reference family reads its onboard equivalent: sticks, attitude
/// set points and (ULog) rates give estimates too.
#[test]
fn each_reference_source_reads_its_onboard_equivalent() {
    let cal = calibrate(&log(Fmt::Tlog, 0.455, 1, 55.0, None), 0.455);
    for (fmt, source, ok) in [
        (Fmt::Ulog, "manual_control_setpoint", true),
        (Fmt::Ulog, "vehicle_attitude_setpoint", true),
        (Fmt::Ulog, "rcin", true),
        (Fmt::DataFlash, "att", true),
        (Fmt::DataFlash, "attitude_target", true),
        // no rates set point in the simulated DataFlash log
        (Fmt::DataFlash, "vehicle_rates_setpoint", false),
    ] {
        let mut c = settings::defaults();
        c.input.reference_source = serde_json::from_value(serde_json::json!(source)).unwrap();
        let s = replay(
            &log(fmt, 0.51, 2, 40.0, None)[..],
            "t",
            &settings::replay(&c),
            Some(&cal),
            |_| {},
        )
        .unwrap();
        if ok {
            assert_eq!(s.status, FileStatus::Ok, "{fmt:?} {source}: {}", s.note);
            let (m, sd) = (s.mass_kg.unwrap(), s.mass_sd_kg.unwrap());
            assert!((m - 0.51).abs() < 4.0 * sd, "{fmt:?} {source}: {m} +- {sd}");
        } else {
            assert_eq!(s.status, FileStatus::NoFlight, "{fmt:?} {source}");
            assert!(s.note.contains("pilot reference"), "{}", s.note);
        }
        assert!(
            s.alerts.iter().all(|a| !a.text.starts_with("LAND")),
            "{fmt:?} {source}"
        );
    }
}

/// GIVEN the same flight as a ULog twice, once in PX4's field order and
/// once with every format's fields shuffled (padding and arrays moved;
/// `valid` and `data_source` before `roll`, `timestamp` anywhere), and a
/// payload change WHEN each is replayed, with every reference source a
/// ULog carries THEN the two summaries are identical but for the file name.
#[test]
fn a_ulog_reads_the_same_whatever_its_field_order() {
    let mut s = Scenario::paper(0.51, 4).with_duration(45.0);
    s.pitch = true;
    s.payload = Some(PayloadStep {
        at_s: 25.0,
        kg: 0.1,
    });
    let f = simulate(&s);
    let o = LogOptions::default();
    let write = |order| {
        let mut out = Vec::new();
        write_ulog_in_order(&mut out, &s, &f, &o, order).unwrap();
        out
    };
    let px4 = write(FieldOrder::AsGiven);
    let cal = calibrate(&log(Fmt::Tlog, 0.455, 1, 30.0, None), 0.455);
    for seed in [1, 2, 3] {
        let shuffled = write(FieldOrder::Shuffled(seed));
        assert_ne!(shuffled, px4, "seed {seed}: the layout differs");
        for source in [
            "rcin",
            "manual_control_setpoint",
            "vehicle_attitude_setpoint",
        ] {
            let mut c = settings::defaults();
            c.input.reference_source = serde_json::from_value(serde_json::json!(source)).unwrap();
            let cfg = settings::replay(&c);
            let a = replay(&px4[..], "px4.ulg", &cfg, Some(&cal), |_| {}).unwrap();
            let mut b = replay(&shuffled[..], "shuffled.ulg", &cfg, Some(&cal), |_| {}).unwrap();
            assert_eq!(a.status, FileStatus::Ok, "{source}: {}", a.note);
            assert!(!a.changes.is_empty(), "{source}");
            assert_eq!(b.file, "shuffled.ulg");
            b.file = a.file.clone();
            // the summary as written: the file's size in bytes is not in it
            // (a shuffled layout pads differently)
            let json = |s: &Summary| serde_json::to_value(s).unwrap();
            assert_eq!(json(&a), json(&b), "seed {seed}, {source}");
        }
    }
}

// ---- damage: the onboard corpus (tests/support/onboard_corpus.rs) ------

fn no_alert(s: &Summary, what: &str) {
    assert!(s.alerts.is_empty(), "{what}: {:?}", s.alerts);
}

/// Every case replayed with a calibration at the flight's own mass: the
/// counts per case, and never an alert.
fn corpus() -> std::collections::BTreeMap<&'static str, (Summary, Vec<u8>)> {
    let cases = onboard_cases(7);
    let cal = calibrate(&cases[0].bytes, 0.455);
    cases
        .into_iter()
        .map(|c| {
            let s = run(&c.bytes, Some(&cal));
            no_alert(&s, c.name);
            (c.name, (s, c.bytes))
        })
        .collect()
}

#[test]
fn the_onboard_corpus_is_read_counted_and_raises_no_alert() {
    let all = corpus();
    let s = |n: &str| &all[n].0;
    for clean in ["ulog_clean", "dataflash_clean"] {
        assert_eq!(s(clean).status, FileStatus::Ok, "{}", s(clean).note);
        assert_eq!(s(clean).messages.corrupt, 0);
    }
    let (u, d) = (s("ulog_clean"), s("dataflash_clean"));

    // truncation: read up to the cut, the cut-off tail one corrupt stretch
    for (cut, full) in [("ulog_truncated", u), ("dataflash_truncated", d)] {
        assert!(s(cut).messages.read < full.messages.read, "{cut}");
        assert_eq!(s(cut).messages.corrupt, 1, "{cut}");
        assert!(s(cut).samples.used < full.samples.used, "{cut}");
    }

    // a corrupt FMT loses its type only
    let c = s("ulog_corrupt_fmt");
    assert_eq!(c.status, FileStatus::NoImu, "{}", c.note);
    assert!(!c.messages.by_type.contains_key("sensor_combined"));
    assert_eq!(
        c.messages.unknown_id, u.messages.by_type["sensor_combined"],
        "its records have no subscription"
    );
    assert_eq!(
        c.messages.by_type["input_rc"],
        u.messages.by_type["input_rc"]
    );
    for name in ["dataflash_corrupt_fmt", "dataflash_fmt_length"] {
        let c = s(name);
        assert_eq!(c.status, FileStatus::NoImu, "{name}: {}", c.note);
        assert!(!c.messages.by_type.contains_key("IMU"), "{name}");
        assert!(c.messages.corrupt > 0, "{name}");
        assert_eq!(
            c.messages.by_type["RCIN"], d.messages.by_type["RCIN"],
            "{name}"
        );
    }

    // unknown ids: skipped whole, nothing of the flight lost
    let c = s("ulog_unknown_id");
    assert_eq!((c.messages.unknown_id, c.messages.corrupt), (5, 0));
    assert_eq!(c.messages.read, u.messages.read);
    assert_eq!(c.mass_kg, u.mass_kg);
    let c = s("dataflash_unknown_id");
    assert_eq!(c.messages.read, d.messages.read);
    assert_eq!((c.messages.corrupt, c.messages.corrupt_bytes), (5, 5 * 15));
    assert_eq!(c.samples.used, d.samples.used);

    // a dropout: counted, and the hole is a gap
    let c = s("ulog_dropout");
    assert_eq!(c.messages.dropouts, 1);
    assert_eq!(
        c.messages.by_type["sensor_combined"],
        u.messages.by_type["sensor_combined"] - 40
    );
    assert!(c.samples.rejected["gap"] >= 1, "{:?}", c.samples.rejected);
    assert_eq!(c.status, FileStatus::Ok, "{}", c.note);

    // sample-time jumps: a new segment
    let c = s("ulog_time_jump");
    assert!(c.samples.rejected["gap"] >= 1, "{:?}", c.samples.rejected);
    assert!(c.segments.len() >= 2, "{:?}", c.segments);
    let c = s("dataflash_time_jump");
    assert!(
        c.samples.rejected["clock_restart"] >= 1,
        "{:?}",
        c.samples.rejected
    );
}

#[test]
fn truncated_onboard_logs_are_read_up_to_any_cut() {
    for fmt in [Onboard::Ulog, Onboard::DataFlash] {
        let b = clean_log(fmt, 7);
        let cal = calibrate(&b, 0.455);
        let full = run(&b, Some(&cal));
        for frac in [0.001, 0.3, 0.5001, 0.77, 0.999] {
            let cut = (b.len() as f64 * frac) as usize;
            let s = run(&b[..cut], Some(&cal));
            assert!(s.messages.read < full.messages.read, "{fmt:?} {frac}");
            assert!(
                s.messages.corrupt <= 1,
                "{fmt:?} {frac}: one cut-off tail at most"
            );
            no_alert(&s, &format!("{fmt:?} cut at {frac}"));
        }
        // a cut inside the ULog header is an error, not a panic
        let s = replay(&b[..10], "t", &replay_cfg(), Some(&cal), |_| {});
        assert_eq!(s.is_err(), fmt == Onboard::Ulog);
    }
}
