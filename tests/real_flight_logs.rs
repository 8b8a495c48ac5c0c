//! The sixteen real flights of the shared data (ten ArduPilot DataFlash
//! logs, ArduCopter 3.2 to 4.5; six PX4 ULogs, v1.9 to v1.16; not
//! committed: read from `../shared/data/real-flight-logs/` beside the
//! checkout, and a missing file fails the test): every record counted per
//! message name and topic exactly as pymavlink's DFReader and pyulog count
//! them (`tests/data/real_flight_logs_counts.json`, made by
//! `tests/data/make_real_flight_counts.py`), every log replayed without an
//! error, and none raising an alert of any kind or a change, uncalibrated,
//! with a calibration from a simulated flight or calibrated on itself
//! (on the axes it estimates); and the two halves of every estimated
//! flight agreeing within 3 combined sd (docs/real-flights.md).

use massest::calibration::Calibration;
use massest::config::ReferenceSource;
use massest::drag_law::MassEstimate;
use massest::estimate::fuse::fuse;
use massest::logs::LogFormat;
use massest::replay::{FileStatus, ReplayConfig, Summary};
use massest::settings;
mod support;
use std::collections::BTreeMap;
use support::real_flights::{dir, names, run, simulated_calibration};

fn expected() -> serde_json::Value {
    serde_json::from_str(include_str!("data/real_flight_logs_counts.json")).unwrap()
}

/// No alert of any kind (no payload warning, no LAND NOW, no INFO) and
/// no change: that a flight manoeuvres too little for a mass of the
/// wanted precision is a note of the summary, not an alert.
fn no_alert(s: &Summary, what: &str) {
    assert!(
        !matches!(s.status, FileStatus::Error | FileStatus::NotALog),
        "{what}: {} ({})",
        s.status,
        s.note
    );
    assert!(s.alerts.is_empty(), "{what}: alerts {:?}", s.alerts);
    assert!(s.changes.is_empty(), "{what}: changes {:?}", s.changes);
    assert_eq!(s.messages.missing_fields, 0, "{what}");
    assert_eq!(s.samples.rejected["nan"], 0, "{what}");
}

/// GIVEN each of the sixteen real logs WHEN replayed uncalibrated and
/// calibrated THEN its records are counted as the Python readers count
/// them, and nothing is alerted.
#[test]
fn sixteen_real_flights_are_read_as_pymavlink_and_pyulog_read_them_and_raise_no_alert() {
    let exp = expected();
    let logs = exp["logs"].as_object().unwrap();
    assert_eq!(logs.len(), 16, "the expected counts cover the 16 flights");
    let on_disk = names().len();
    assert_eq!(on_disk, 16, "{}", dir().display());
    let cfg = settings::replay(&settings::defaults());
    let cal = simulated_calibration();
    let names: Vec<&String> = logs.keys().collect();
    // two threads: the machine's cores, the 35 MB read twice in reasonable time
    let half = names.len().div_ceil(2);
    std::thread::scope(|sc| {
        for part in names.chunks(half) {
            let (cfg, cal, logs) = (&cfg, &cal, logs);
            sc.spawn(move || {
                for name in part {
                    let e = &logs[name.as_str()];
                    let s = run(name, cfg, None);
                    assert_eq!(s.format_name(), e["format"].as_str().unwrap(), "{name}");
                    let by_type: BTreeMap<String, u64> =
                        serde_json::from_value(e["by_type"].clone()).unwrap();
                    assert_eq!(s.messages.by_type, by_type, "{name}");
                    assert_eq!(s.messages.read, by_type.values().sum::<u64>(), "{name}");
                    if s.format == Some(LogFormat::Ulog) {
                        assert_eq!(
                            s.messages.dropouts,
                            e["dropouts"].as_u64().unwrap(),
                            "{name}"
                        );
                        let d = s.messages.duration_s.unwrap();
                        let want = e["duration_s"].as_f64().unwrap();
                        assert!((d - want).abs() < 1e-3, "{name}: {d} s, pyulog {want} s");
                    }
                    // every log has an IMU stream massest reads
                    assert_ne!(s.status, FileStatus::NoImu, "{name}: {}", s.note);
                    assert!(s.imu_rate_hz.is_some(), "{name}");
                    no_alert(&s, &format!("{name}, uncalibrated"));
                    let c = run(name, cfg, Some(cal));
                    no_alert(&c, &format!("{name}, calibrated"));
                    assert_eq!(c.messages, s.messages, "{name}");
                }
            });
        }
    });
}

/// GIVEN the ArduCopter 3.2 and 3.3 logs (`TimeMS` columns, EV without a
/// time) WHEN replayed THEN the IMU is read at its logged rate, the log
/// spans what the README says, and the airborne part (EV 28 to EV 18) is
/// flown: samples reach the estimators.
#[test]
fn arducopter_3_2_and_3_3_logs_are_read_with_their_time_ms_clock() {
    let cfg = settings::replay(&settings::defaults());
    // file, duration s (the README's), IMU Hz
    for (name, duration, hz) in [
        ("erle-pxf_2014-11-10_103.BIN", 211.6, 50.0),
        ("erle-pxf_2014-11-26_181.BIN", 124.4, 50.0),
        ("erle-pxf_2014-12-05_218.BIN", 335.0, 50.0),
        ("peterbarker_1.BIN", 847.3, 50.0),
        ("peterbarker_3.BIN", 144.9, 47.6),
    ] {
        let s = run(name, &cfg, None);
        let d = s.messages.duration_s.unwrap();
        assert!((d - duration).abs() < 0.1, "{name}: {d} s");
        let r = s.imu_rate_hz.unwrap();
        assert!((r - hz).abs() < 1.0, "{name}: {r} Hz");
        assert!(s.samples.used > 1000, "{name}: {} used", s.samples.used);
        assert_eq!(s.status, FileStatus::NoCalibration, "{name}: {}", s.note);
    }
}

/// GIVEN a 3.2 log with IMU and IMU2 (no `I` column), and a 4.5 log of
/// IMU records numbered by `I` WHEN `input.imu_instance` picks one THEN
/// each reads its own records, the others counted as another IMU source.
#[test]
fn the_imu_instance_picks_imu_or_imu2_or_the_i_column() {
    let other = |name: &str, instance: u8| {
        let mut c = settings::defaults();
        c.input.imu_instance = instance;
        let s = run(name, &settings::replay(&c), None);
        assert!(s.imu_rate_hz.is_some(), "{name} instance {instance}");
        s.samples.rejected["other_imu_source"]
    };
    let exp = expected();
    let n = |name: &str, t: &str| exp["logs"][name]["by_type"][t].as_u64().unwrap();
    let old = "peterbarker_3.BIN";
    assert_eq!(other(old, 0), n(old, "IMU2"));
    assert_eq!(other(old, 1), n(old, "IMU"));
    // three IMUs in one message: each record is one instance's
    let new = "quiver-pt1_f001_00000087.BIN";
    let total = n(new, "IMU");
    let own: u64 = (0..3).map(|i| total - other(new, i)).sum();
    assert_eq!(own, total);
    assert!(other(new, 0) < total);
}

/// GIVEN the ArduCopter 4.5 logs, opened after their arming (no EV 10, no
/// ARM 1: AUTO_ARMED, EV 15, is their first sign of it), their IMU at
/// 25 Hz WHEN replayed with the default settings (the IMU rate floor at
/// 20 Hz) THEN their flight is found (samples reach the estimators), and
/// nothing is alerted.
#[test]
fn logs_opened_after_arming_are_armed_from_auto_armed() {
    let cfg = settings::replay(&settings::defaults());
    for name in [
        "quiver-pt1_f001_00000087.BIN",
        "quiver-pt1_f002_00000090.BIN",
        "quiver-pt1_f006_00000108.BIN",
        "quiver-pt1_f006_00000130.BIN",
    ] {
        let s = run(name, &cfg, None);
        assert_eq!(s.status, FileStatus::NoCalibration, "{name}: {}", s.note);
        assert!(s.samples.used > 2000, "{name}: {}", s.samples.used);
        no_alert(&s, name);
    }
}

/// The axes of the headline method's final ratio in a summary.
fn ratio_axes(s: &Summary) -> Vec<String> {
    s.estimates
        .get(s.method.as_str())
        .map(|e| e.ratio.keys().cloned().collect())
        .unwrap_or_default()
}

/// GIVEN each real flight whose replay gives a ratio on some axis WHEN
/// calibrated at an assumed 1.2 kg THEN the calibration is made on the
/// axes it estimates (one is enough), saved, loaded and used: the
/// calibrated replay estimates a mass on those axes and no ratio at its
/// floor makes one.
#[test]
fn every_real_flight_with_a_ratio_calibrates_on_the_axes_it_estimates() {
    let d = settings::defaults();
    let cfg = settings::replay(&d);
    let ccfg = settings::calibrate(&d, None);
    let dcfg = settings::driver(&d);
    let tmp = std::env::temp_dir().join(format!("massest-real-cal-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let mut calibrated = 0;
    for name in expected()["logs"].as_object().unwrap().keys() {
        let s = run(name, &cfg, None);
        if ratio_axes(&s).is_empty() {
            continue;
        }
        let bytes = std::fs::read(dir().join(name)).unwrap();
        let cal = massest::calibrate_logs::calibrate(
            vec![(name.clone(), 1.2, &bytes[..])],
            &ccfg,
            &dcfg,
            0,
        )
        .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(!cal.axes.is_empty(), "{name}");
        let path = tmp.join(format!("{name}.json"));
        cal.save(&path).unwrap();
        let loaded = Calibration::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(loaded.axes.len(), cal.axes.len(), "{name}");
        let c = run(name, &cfg, Some(&loaded));
        no_alert(&c, &format!("{name}, calibrated on itself"));
        let e = &c.estimates[c.method.as_str()];
        for axis in e.ratio.keys() {
            assert!(
                loaded.axes.contains_key(axis),
                "{name}: {axis} uncalibrated"
            );
        }
        if let Some(m) = c.mass_kg {
            assert!(m.is_finite() && m < 1e3, "{name}: mass {m} kg");
        }
        calibrated += 1;
    }
    std::fs::remove_dir_all(&tmp).ok();
    assert!(calibrated >= 12, "{calibrated} flights calibrated");
}

/// The ratio and sd per axis the summary's mass is made of: the span
/// since take-off (or the last change) pooled over its segments.
fn ratios(s: &Summary) -> BTreeMap<String, [f64; 2]> {
    s.pooled
        .flight
        .iter()
        .map(|(axis, p)| (axis.clone(), [p.ratio, p.sd]))
        .collect()
}

/// The replay settings with `input.reference_source` set to `source`.
fn with_reference(source: ReferenceSource) -> ReplayConfig {
    with_reference_refits(source, settings::defaults().estimator.instrument_refits)
}

/// [`with_reference`] with `estimator.instrument_refits` set to `refits`.
fn with_reference_refits(source: ReferenceSource, refits: u32) -> ReplayConfig {
    let mut d = settings::defaults();
    d.input.reference_source = source;
    d.estimator.instrument_refits = refits;
    settings::replay(&d)
}

/// The z of every pair of halves both of which estimate an axis: each
/// estimated flight's airborne part (the first segment's start to the last
/// one's end) replayed in two halves (`--to` and `--from` its midpoint).
fn halves_z(cfg: &ReplayConfig) -> Vec<(String, f64)> {
    use massest::replay::LogRange;
    let mut out = Vec::new();
    for name in expected()["logs"].as_object().unwrap().keys() {
        let s = run(name, cfg, None);
        let (Some(first), Some(last)) = (s.segments.first(), s.segments.last()) else {
            continue;
        };
        if ratios(&s).is_empty() {
            continue;
        }
        let mid = 0.5 * (first.t_start_s + last.t_end_s);
        let half = |from_s: f64, to_s: Option<f64>| {
            let mut c = cfg.clone();
            c.reader.range = Some(LogRange { from_s, to_s });
            ratios(&run(name, &c, None))
        };
        let (a, b) = (half(0.0, Some(mid)), half(mid, None));
        for (axis, [ra, sa]) in &a {
            if let Some([rb, sb]) = b.get(axis) {
                let z = (ra - rb) / (sa * sa + sb * sb).sqrt();
                let what = format!("{name} {axis}: {ra:.3} +- {sa:.3} against {rb:.3} +- {sb:.3}");
                out.push((what, z));
            }
        }
    }
    out
}

/// GIVEN each real flight with a ratio WHEN its airborne part is replayed
/// in two halves THEN on every axis both halves estimate, their pooled
/// ratios agree within 3 combined sd, with the default reference and with
/// `auto` (a flight-mode change splits the segment, the span pools them):
/// the sd holds on real data. The rms of the z is printed (docs/real-flights.md).
/// Also under `auto` with `estimator.instrument_refits = 4` (the instrument
/// model refitted at 80 s too: docs/real-flights.md).
#[test]
fn the_two_halves_of_every_estimated_real_flight_agree_within_3_sd() {
    let settings = [
        (ReferenceSource::RcChannels, 3),
        (ReferenceSource::Auto, 3),
        (ReferenceSource::Auto, 4),
    ];
    for (source, refits) in settings {
        let z = halves_z(&with_reference_refits(source, refits));
        let rms = (z.iter().map(|(_, z)| z * z).sum::<f64>() / z.len() as f64).sqrt();
        println!(
            "{source:?}, {refits} refits: {} pairs, rms z {rms:.2}",
            z.len()
        );
        for (what, z) in &z {
            println!("  {what}: {z:+.2} sd");
            assert!(
                z.abs() <= 3.0,
                "{source:?} {refits} refits {what}: {z:+.2} sd"
            );
        }
        assert!(
            z.len() >= 10,
            "{source:?} {refits} refits: {} pairs of halves compared",
            z.len()
        );
    }
}

/// GIVEN quiver 130 (a 3.4 s POSHOLD take-off, then a 111 s AUTO mission)
/// under `auto` WHEN its segment's instrument model is also refitted at 80 s
/// (`estimator.instrument_refits` 4; the last refit is at 40 s with 3) THEN
/// the pitch's pooled sd is less than half of the one with 3 refits, the
/// two ratios agree within that larger sd, and neither raises an alert: a
/// model fitted on the mission's first 40 s is a poor one for the rest.
#[test]
fn a_later_instrument_refit_sharpens_a_long_autonomous_flight() {
    let name = "quiver-pt1_f006_00000130.BIN";
    let three = run(name, &with_reference_refits(ReferenceSource::Auto, 3), None);
    let four = run(name, &with_reference_refits(ReferenceSource::Auto, 4), None);
    no_alert(&three, "3 refits");
    no_alert(&four, "4 refits");
    let [a3, s3] = ratios(&three)["pitch"];
    let [a4, s4] = ratios(&four)["pitch"];
    assert!(s4 < 0.5 * s3, "pitch sd {s4} (4 refits) against {s3} (3)");
    assert!(
        (a4 - a3).abs() < s3,
        "pitch {a4} +- {s4} against {a3} +- {s3}"
    );
}

/// GIVEN a flight cut into segments by its flight modes (erle-pxf 103 under
/// `auto`: ten segments, no change) WHEN replayed calibrated THEN the summary's
/// mass is the drag law's mass of the pooled ratios, from more than one
/// segment, and more precise than the last segment's alone.
#[test]
fn a_flight_split_by_its_modes_reports_the_mass_of_its_pooled_segments() {
    let cal = simulated_calibration();
    let s = run(
        "erle-pxf_2014-11-10_103.BIN",
        &with_reference(ReferenceSource::Auto),
        Some(&cal),
    );
    assert!(
        s.segments.len() > 2 && s.changes.is_empty(),
        "{:?}",
        s.segments
    );
    let laws = cal.laws();
    let masses: Vec<MassEstimate> = ["roll", "pitch"]
        .iter()
        .zip(&laws)
        .filter_map(|(axis, law)| {
            let p = s.pooled.flight.get(*axis)?;
            law.mass(p.ratio, p.sd * p.sd).ok()
        })
        .collect();
    let want = fuse(&masses).expect("a pooled mass");
    assert!(
        s.pooled.flight.values().any(|p| p.segments > 1),
        "{:?}",
        s.pooled
    );
    let (m, sd) = (s.mass_kg.unwrap(), s.mass_sd_kg.unwrap());
    assert!(
        (m - want.mass).abs() < 1e-9 * want.mass,
        "{m} against {}",
        want.mass
    );
    assert!(
        (sd - want.sd()).abs() < 1e-6 * want.sd(),
        "{sd} against {}",
        want.sd()
    );
    let last = s
        .segments
        .iter()
        .rev()
        .find_map(|g| g.mass_sd_kg.zip(g.mass_kg));
    let (last_sd, last_m) = last.expect("a segment with a mass");
    assert!(
        sd / m < last_sd / last_m,
        "pooled {sd} / {m} against the last segment's {last_sd} / {last_m}"
    );
}

/// GIVEN peterbarker_1 (8 flights in one log, each ended by a landing the
/// log reports, EV 18, without a disarm) WHEN replayed under `auto` THEN
/// the summary's span is the last flight's alone (since take-off), while
/// `since_change` pools the segments of every flight.
#[test]
fn a_landing_ends_the_pooled_span_and_since_change_spans_the_flights() {
    let s = run(
        "peterbarker_1.BIN",
        &with_reference(ReferenceSource::Auto),
        None,
    );
    let n = |m: &BTreeMap<String, massest::replay::PooledAxis>| {
        m.values().map(|p| p.segments).max().unwrap_or(0)
    };
    let (flight, log) = (n(&s.pooled.flight), n(&s.pooled.since_change));
    assert!(
        flight >= 1 && log > flight + 4,
        "flight {flight}, since change {log}: {:?}",
        s.pooled
    );
    // the last flight is one segment: its pool is that segment's ratio
    let ivb = &s.estimates["ivb"].ratio;
    for (axis, p) in &s.pooled.flight {
        assert_eq!([p.ratio, p.sd], ivb[axis], "{axis}");
    }
}
