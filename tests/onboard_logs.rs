//! Onboard logs end to end: the four real PX4 logs of the shared data read
//! exactly as pyulog reads them (and nothing estimated from them); the same
//! simulated flight as a tlog, a ULog and a DataFlash log calibrates and
//! replays to the same numbers; every damage case of the onboard-log issue
//! (truncation, a corrupt FMT, an unknown id, a dropout, a sample-time
//! jump) read without a panic, counted, and raising no alert.

use massest::calibration::Calibration;
use massest::logs::simulated::{write_dataflash, write_ulog};
use massest::mavlink::flight_log::{LogOptions, write_flight};
use massest::replay::{ReplayConfig, Summary, replay};
use massest::settings;
use massest::sim::{PayloadStep, Scenario, simulate};
use std::path::PathBuf;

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
    massest::calibrate::calibrate(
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
    let Ok(counts) = std::fs::read_to_string(dir.join("pyulog_counts.json")) else {
        eprintln!("skipped: {} is not there", dir.display());
        return;
    };
    let expected: serde_json::Value = serde_json::from_str(&counts).unwrap();
    let cal = calibrate(&log(Fmt::Tlog, 0.455, 1, 30.0, None), 0.455);
    let mut checked = 0;
    for (name, exp) in expected.as_object().unwrap() {
        let file = std::fs::File::open(dir.join(name)).unwrap();
        let s = replay(
            std::io::BufReader::new(file),
            name,
            &replay_cfg(),
            Some(&cal),
            |_| {},
        )
        .unwrap();
        assert_eq!(s.format, "ulog", "{name}");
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
        assert_ne!(s.status, "ok", "{name}");
        assert!(s.mass_kg.is_none() && s.segments.is_empty(), "{name}");
        assert!(s.alerts.is_empty() && s.changes.is_empty(), "{name}");
        assert!(s.note.contains("nothing estimated"), "{name}: {}", s.note);
        checked += 1;
    }
    assert_eq!(checked, 4);
    // the bench log never armed, and says so
    let f = std::fs::File::open(dir.join("sample.ulg")).unwrap();
    let s = replay(f, "sample.ulg", &replay_cfg(), None, |_| {}).unwrap();
    assert_eq!(s.status, "no_flight");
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
    assert_eq!(t.status, "ok", "{}", t.note);
    assert_eq!(t.changes.len(), 1);
    for (f, s) in ALL.iter().zip(&runs).skip(1) {
        assert_eq!(s.status, "ok", "{f:?}: {}", s.note);
        assert_eq!(s.format, if *f == Fmt::Ulog { "ulog" } else { "dataflash" });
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
            assert_eq!(s.status, "ok", "{fmt:?} {source}: {}", s.note);
            let (m, sd) = (s.mass_kg.unwrap(), s.mass_sd_kg.unwrap());
            assert!((m - 0.51).abs() < 4.0 * sd, "{fmt:?} {source}: {m} +- {sd}");
        } else {
            assert_eq!(s.status, "no_flight", "{fmt:?} {source}");
            assert!(s.note.contains("pilot reference"), "{}", s.note);
        }
        assert!(
            s.alerts.iter().all(|a| !a.text.starts_with("LAND")),
            "{fmt:?} {source}"
        );
    }
}

// ---- damage -------------------------------------------------------------

/// A ULog file as (header, records of (type, payload)).
fn ulog_records(b: &[u8]) -> (Vec<u8>, Vec<(u8, Vec<u8>)>) {
    let mut out = Vec::new();
    let mut at = 16;
    while at + 3 <= b.len() {
        let size = usize::from(u16::from_le_bytes([b[at], b[at + 1]]));
        out.push((b[at + 2], b[at + 3..at + 3 + size].to_vec()));
        at += 3 + size;
    }
    (b[..16].to_vec(), out)
}

fn ulog_bytes(header: &[u8], recs: &[(u8, Vec<u8>)]) -> Vec<u8> {
    let mut out = header.to_vec();
    for (t, p) in recs {
        out.extend_from_slice(&(p.len() as u16).to_le_bytes());
        out.push(*t);
        out.extend_from_slice(p);
    }
    out
}

/// The msg_id of a subscribed topic.
fn ulog_id(recs: &[(u8, Vec<u8>)], topic: &str) -> u16 {
    recs.iter()
        .find(|(t, p)| *t == b'A' && &p[3..] == topic.as_bytes())
        .map(|(_, p)| u16::from_le_bytes([p[1], p[2]]))
        .unwrap()
}

/// A DataFlash log as records of (type, payload), with the lengths its FMTs give.
fn df_records(b: &[u8]) -> Vec<(u8, Vec<u8>)> {
    let mut len = vec![0usize; 256];
    len[0x80] = 89;
    let mut out = Vec::new();
    let mut at = 0;
    while at + 3 <= b.len() {
        let t = b[at + 2];
        let n = len[usize::from(t)];
        let p = b[at + 3..at + n].to_vec();
        if t == 0x80 {
            len[usize::from(p[0])] = usize::from(p[1]);
        }
        out.push((t, p));
        at += n;
    }
    out
}

fn df_bytes(recs: &[(u8, Vec<u8>)]) -> Vec<u8> {
    let mut out = Vec::new();
    for (t, p) in recs {
        out.extend_from_slice(&[0xA3, 0x95, *t]);
        out.extend_from_slice(p);
    }
    out
}

fn df_type(recs: &[(u8, Vec<u8>)], name: &str) -> u8 {
    recs.iter()
        .find(|(t, p)| {
            *t == 0x80
                && p[2..6].starts_with(name.as_bytes())
                && (name.len() == 4 || p[2 + name.len()] == 0)
        })
        .map(|(_, p)| p[0])
        .unwrap()
}

fn no_alert(s: &Summary, what: &str) {
    assert!(s.alerts.is_empty(), "{what}: {:?}", s.alerts);
}

/// A flight calibrated at its own mass: damage must not make it raise an alert.
fn clean(fmt: Fmt) -> (Vec<u8>, Calibration, Summary) {
    let b = log(fmt, 0.455, 7, 40.0, None);
    let cal = calibrate(&b, 0.455);
    let s = run(&b, Some(&cal));
    assert_eq!(s.status, "ok", "{}", s.note);
    no_alert(&s, "clean");
    (b, cal, s)
}

#[test]
fn truncated_onboard_logs_are_read_up_to_the_cut() {
    for fmt in [Fmt::Ulog, Fmt::DataFlash] {
        let (b, cal, full) = clean(fmt);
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
        if fmt == Fmt::Ulog {
            assert!(s.is_err());
        }
    }
}

#[test]
fn a_corrupt_fmt_record_loses_its_type_only() {
    // ULog: the IMU topic's format garbled -> its subscription is refused
    let (b, cal, _) = clean(Fmt::Ulog);
    let (h, mut recs) = ulog_records(&b);
    for (t, p) in recs.iter_mut() {
        if *t == b'F' && p.starts_with(b"sensor_combined:") {
            let bad = String::from_utf8_lossy(p).replace("float[3] gyro_rad", "flaot[3] gyro_rad");
            *p = bad.into_bytes();
        }
    }
    let s = run(&ulog_bytes(&h, &recs), Some(&cal));
    assert_eq!(s.status, "no_imu", "{}", s.note);
    assert!(!s.messages.by_type.contains_key("sensor_combined"));
    assert!(
        s.messages.unknown_id > 0,
        "its records have no subscription"
    );
    no_alert(&s, "ulog corrupt FMT");
    // DataFlash: the IMU FMT with a type character pymavlink refuses
    let (b, cal, _) = clean(Fmt::DataFlash);
    let mut recs = df_records(&b);
    let imu = df_type(&recs, "IMU");
    for (t, p) in recs.iter_mut() {
        if *t == 0x80 && p[0] == imu {
            p[6] = b'w';
        }
    }
    let s = run(&df_bytes(&recs), Some(&cal));
    assert_eq!(s.status, "no_imu", "{}", s.note);
    assert!(!s.messages.by_type.contains_key("IMU"));
    assert!(s.messages.corrupt > 0);
    assert!(s.messages.by_type["RCIN"] > 0, "other types still read");
    no_alert(&s, "dataflash corrupt FMT");
    // DataFlash: a FMT whose stated length does not match its columns
    let mut recs = df_records(&b);
    for (t, p) in recs.iter_mut() {
        if *t == 0x80 && p[0] == imu {
            p[1] -= 4;
        }
    }
    let s = run(&df_bytes(&recs), Some(&cal));
    assert_eq!(s.status, "no_imu", "{}", s.note);
    no_alert(&s, "dataflash FMT length");
}

#[test]
fn unknown_ids_are_skipped_whole() {
    let (b, cal, full) = clean(Fmt::Ulog);
    let (h, mut recs) = ulog_records(&b);
    let at = recs.len() / 2;
    for k in 0..5 {
        recs.insert(
            at + k * 100,
            (b'D', vec![0xEE, 0x7E, 1, 2, 3, 4, 5, 6, 7, 8]),
        );
    }
    recs.insert(at + 1, (b'X', vec![9; 30])); // a message type from a newer PX4
    let s = run(&ulog_bytes(&h, &recs), Some(&cal));
    assert_eq!(s.messages.unknown_id, 5);
    assert_eq!(s.messages.read, full.messages.read);
    assert_eq!(s.messages.corrupt, 0);
    assert_eq!(s.mass_kg, full.mass_kg, "nothing of the flight lost");
    no_alert(&s, "ulog unknown id");

    let (b, cal, full) = clean(Fmt::DataFlash);
    let mut recs = df_records(&b);
    let at = recs.len() / 2;
    for k in 0..5 {
        recs.insert(at + k * 100, (200, vec![1; 12])); // a type without FMT
    }
    let s = run(&df_bytes(&recs), Some(&cal));
    assert_eq!(s.messages.read, full.messages.read);
    assert_eq!(s.messages.corrupt, 5, "each is a skipped stretch");
    assert_eq!(s.messages.corrupt_bytes, 5 * 15);
    assert_eq!(s.samples.used, full.samples.used);
    no_alert(&s, "dataflash unknown type");
}

#[test]
fn ulog_dropouts_are_counted_and_the_hole_is_a_gap() {
    let (b, cal, full) = clean(Fmt::Ulog);
    let (h, mut recs) = ulog_records(&b);
    let imu = ulog_id(&recs, "sensor_combined");
    // the logger lost 200 ms mid-flight: a dropout record where the IMU records are missing
    let data: Vec<usize> = recs
        .iter()
        .enumerate()
        .filter(|(_, (t, p))| *t == b'D' && u16::from_le_bytes([p[0], p[1]]) == imu)
        .map(|(i, _)| i)
        .collect();
    let (from, to) = (data[4000], data[4040]);
    recs.drain(from..to);
    recs.insert(from, (b'O', 200u16.to_le_bytes().to_vec()));
    let s = run(&ulog_bytes(&h, &recs), Some(&cal));
    assert_eq!(s.messages.dropouts, 1);
    assert_eq!(
        s.messages.by_type["sensor_combined"],
        full.messages.by_type["sensor_combined"] - 40
    );
    assert!(s.samples.rejected["gap"] >= 1, "{:?}", s.samples.rejected);
    assert_eq!(s.status, "ok", "{}", s.note);
    no_alert(&s, "ulog dropout");
}

#[test]
fn a_sample_time_jump_starts_a_new_segment_without_an_alert() {
    // ULog: sensor_combined timestamps jump 20 s ahead mid-flight
    let (b, cal, _) = clean(Fmt::Ulog);
    let (h, mut recs) = ulog_records(&b);
    let imu = ulog_id(&recs, "sensor_combined");
    let mut n = 0;
    for (t, p) in recs.iter_mut() {
        if *t == b'D' && u16::from_le_bytes([p[0], p[1]]) == imu {
            n += 1;
            if n > 4000 {
                let ts = u64::from_le_bytes(p[2..10].try_into().unwrap()) + 20_000_000;
                p[2..10].copy_from_slice(&ts.to_le_bytes());
            }
        }
    }
    let s = run(&ulog_bytes(&h, &recs), Some(&cal));
    assert!(s.samples.rejected["gap"] >= 1, "{:?}", s.samples.rejected);
    assert!(s.segments.len() >= 2, "{:?}", s.segments);
    no_alert(&s, "ulog time jump");
    // DataFlash: IMU TimeUS jumps back 3 s (a sensor restart)
    let (b, cal, _) = clean(Fmt::DataFlash);
    let mut recs = df_records(&b);
    let imu = df_type(&recs, "IMU");
    let mut n = 0;
    for (t, p) in recs.iter_mut() {
        if *t == imu {
            n += 1;
            if n > 4000 {
                let ts = u64::from_le_bytes(p[0..8].try_into().unwrap()) - 3_000_000;
                p[0..8].copy_from_slice(&ts.to_le_bytes());
            }
        }
    }
    let s = run(&df_bytes(&recs), Some(&cal));
    assert!(
        s.samples.rejected["clock_restart"] >= 1,
        "{:?}",
        s.samples.rejected
    );
    no_alert(&s, "dataflash time jump");
}
