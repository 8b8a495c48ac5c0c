//! Flight logs end to end: simulate, calibrate, replay; every damage case
//! of the flight-log issue, each asserting the counts and that damaged
//! data raises no alert.

use massest::calibrate::CalibrateConfig;
use massest::calibration::Calibration;
use massest::logs::simulated::write_flight;
use massest::logs::tlog::TlogReader;
use massest::mavlink::dialect::MavMessage;
use massest::mavlink::flight_log::LogOptions;
use massest::replay::{FileStatus, ReplayConfig, Summary, replay};
use massest::settings;
use massest::sim::{PayloadStep, Scenario, simulate};
use mavlink::{MavlinkVersion, Message};

fn log(
    mass: f64,
    seed: u64,
    duration: f64,
    gamma: f64,
    payload: Option<PayloadStep>,
    version: MavlinkVersion,
) -> Vec<u8> {
    let mut s = Scenario::paper(mass, seed).with_duration(duration);
    s.pitch = true;
    s.gamma = gamma;
    s.payload = payload;
    let f = simulate(&s);
    let mut out = Vec::new();
    let opts = LogOptions {
        version,
        ..LogOptions::default()
    };
    write_flight(&mut out, &s, &f, &opts).unwrap();
    out
}

fn cal_cfg(gamma: Option<f64>) -> CalibrateConfig {
    settings::calibrate(&settings::defaults(), gamma)
}

fn replay_cfg() -> ReplayConfig {
    settings::replay(&settings::defaults())
}

/// Calibrates from tlogs in memory through the driver, as the CLI does.
fn calibrate(
    flights: Vec<(String, f64, &[u8])>,
    cfg: &CalibrateConfig,
    now: u64,
) -> Result<Calibration, massest::calibrate::CalibrateError> {
    massest::calibrate_logs::calibrate(flights, cfg, &settings::driver(&settings::defaults()), now)
}

fn run(bytes: &[u8], cal: Option<&Calibration>) -> Summary {
    replay(bytes, "test.tlog", &replay_cfg(), cal, |_| {}).unwrap()
}

fn calibration_455() -> Calibration {
    let reference = log(0.455, 1, 55.0, 0.0, None, MavlinkVersion::V2);
    calibrate(
        vec![("ref.tlog".to_string(), 0.455, &reference[..])],
        &cal_cfg(None),
        0,
    )
    .unwrap()
}

/// Record boundaries of a log (offsets where records start).
fn boundaries(bytes: &[u8]) -> Vec<usize> {
    let mut out = vec![0];
    let mut at = 0;
    while at + 9 < bytes.len() {
        let stx = bytes[at + 8];
        let plen = bytes[at + 9] as usize;
        let len = if stx == 0xFE {
            6 + plen + 2
        } else {
            10 + plen + 2 + if bytes[at + 10] & 1 != 0 { 13 } else { 0 }
        };
        at += 8 + len;
        out.push(at);
    }
    out
}

/// GIVEN three simulated masses WHEN the first calibrates THEN the others
/// replay to their mass within the stated uncertainty.
#[test]
fn round_trip_simulate_calibrate_replay() {
    let cal = calibration_455();
    assert_eq!(cal.axes.len(), 2);
    for (mass, seed) in [(0.510, 2), (0.582, 3)] {
        let s = run(
            &log(mass, seed, 55.0, 0.0, None, MavlinkVersion::V2),
            Some(&cal),
        );
        assert_eq!(s.status, FileStatus::Ok, "{}", s.note);
        let (m, sd) = (s.mass_kg.unwrap(), s.mass_sd_kg.unwrap());
        assert!((m - mass).abs() < 4.0 * sd, "{mass}: {m} +- {sd}");
        assert!(sd < 0.02, "{sd}");
    }
}

/// GIVEN gamma = 0.5 flights WHEN two masses calibrate THEN the fitted law
/// gives the third mass, where the paper's law is far off.
#[test]
fn fitted_drag_exponent_round_trip() {
    let a = log(0.455, 11, 55.0, 0.5, None, MavlinkVersion::V2);
    let b = log(0.582, 12, 55.0, 0.5, None, MavlinkVersion::V2);
    let cal = calibrate(
        vec![("a".into(), 0.455, &a[..]), ("b".into(), 0.582, &b[..])],
        &cal_cfg(None),
        0,
    )
    .unwrap();
    assert!(
        cal.gamma_fitted && (cal.gamma - 0.5).abs() < 4.0 * cal.gamma_sd,
        "{} +- {}",
        cal.gamma,
        cal.gamma_sd
    );
    let flight = log(0.510, 13, 55.0, 0.5, None, MavlinkVersion::V2);
    let s = run(&flight, Some(&cal));
    let (m, sd) = (s.mass_kg.unwrap(), s.mass_sd_kg.unwrap());
    assert!((m - 0.510).abs() < 4.0 * sd, "fitted law: {m} +- {sd}");
    let paper = calibrate(vec![("a".into(), 0.455, &a[..])], &cal_cfg(Some(0.0)), 0).unwrap();
    let p = run(&flight, Some(&paper)).mass_kg.unwrap();
    assert!(
        (p - 0.510).abs() > 0.015,
        "the paper's law is biased here: {p}"
    );
}

#[test]
fn without_calibration_the_ratio_is_reported() {
    let s = run(&log(0.455, 4, 30.0, 0.0, None, MavlinkVersion::V2), None);
    assert_eq!(s.status, FileStatus::NoCalibration);
    assert!(s.mass_kg.is_none() && s.alerts.is_empty());
    let [a, sd] = s.estimates["ivb"].ratio["roll"];
    assert!((a - 0.36 / 0.455).abs() < 4.0 * sd, "{a} +- {sd}");
}

#[test]
fn mavlink1_and_mixed_versions_read_alike() {
    let v1 = log(0.455, 5, 20.0, 0.0, None, MavlinkVersion::V1);
    let v2 = log(0.455, 5, 20.0, 0.0, None, MavlinkVersion::V2);
    let (s1, s2) = (run(&v1, None), run(&v2, None));
    assert_eq!(s1.messages.read, s2.messages.read);
    assert_eq!(s1.estimates["ivb"].ratio, s2.estimates["ivb"].ratio);
    // half v1, half v2
    let (b1, b2) = (boundaries(&v1), boundaries(&v2));
    let half = b1.len() / 2;
    let mut mixed = v1[..b1[half]].to_vec();
    mixed.extend_from_slice(&v2[b2[half]..]);
    let s = run(&mixed, None);
    assert_eq!((s.messages.read, s.messages.corrupt), (s1.messages.read, 0));
}

/// Each damage case: the counts say what happened, no panic, no alert.
#[test]
fn damage_cases_are_counted_and_raise_no_alert() {
    let cal = calibration_455();
    let good = log(0.455, 6, 40.0, 0.0, None, MavlinkVersion::V2);
    let b = boundaries(&good);
    let clean = run(&good, Some(&cal));
    assert!(clean.alerts.is_empty(), "{:?}", clean.alerts);
    let n = clean.messages.read;
    let mid = b[b.len() / 2];

    // garbage between records
    let mut g = good[..mid].to_vec();
    g.extend_from_slice(&[
        0xFD, 0x09, 0x00, 0xFE, 0xFE, 0x13, 0x00, 0xAA, 0x55, 0xFD, 0x01,
    ]);
    g.extend_from_slice(&good[mid..]);
    let s = run(&g, Some(&cal));
    assert_eq!(
        (
            s.messages.read,
            s.messages.corrupt,
            s.messages.corrupt_bytes
        ),
        (n, 1, 11)
    );

    // a bad CRC: one record lost
    let mut c = good.clone();
    c[mid + 8 + 12] ^= 0x5A;
    let s = run(&c, Some(&cal));
    assert_eq!((s.messages.read, s.messages.corrupt), (n - 1, 1));

    // a bad length field: one record lost, the reader resynchronises
    let mut l = good.clone();
    l[mid + 9] = l[mid + 9].wrapping_add(7);
    let s = run(&l, Some(&cal));
    assert_eq!((s.messages.read, s.messages.corrupt), (n - 1, 1));

    // a record cut off at the end
    let s = run(&good[..good.len() - 7], Some(&cal));
    assert_eq!((s.messages.read, s.messages.corrupt), (n - 1, 1));

    // an unknown message id, valid in shape: skipped whole, not corrupt
    let mut u = good[..mid].to_vec();
    u.extend_from_slice(&good[mid..mid + 8]);
    u.extend_from_slice(&[
        0xFD, 2, 0, 0, 0, 1, 1, 0xEF, 0xBE, 0x0F, 0x11, 0x22, 0x33, 0x44,
    ]);
    u.extend_from_slice(&good[mid..]);
    let s = run(&u, Some(&cal));
    assert_eq!(
        (s.messages.read, s.messages.corrupt, s.messages.unknown_id),
        (n, 0, 1)
    );

    // a signed frame (flag, CRC over the new header, 13 signature bytes): read
    let rec = &good[b[10]..b[11]];
    assert_eq!(rec[8], 0xFD);
    let mut signed = rec.to_vec();
    signed[10] |= 0x01;
    let plen = signed[9] as usize;
    let id = u32::from_le_bytes([signed[15], signed[16], signed[17], 0]);
    let crc = mavlink::calculate_crc(&signed[9..18 + plen], MavMessage::extra_crc(id));
    signed[18 + plen..20 + plen].copy_from_slice(&crc.to_le_bytes());
    signed.extend_from_slice(&[7; 13]);
    let mut sg = good[..b[11]].to_vec();
    sg.extend_from_slice(&signed);
    sg.extend_from_slice(&good[b[11]..]);
    let s = run(&sg, Some(&cal));
    assert_eq!((s.messages.read, s.messages.corrupt), (n + 1, 0));

    // unknown incompatibility flags: dropped as corrupt
    let mut f = good.clone();
    f[mid + 10] = 0x04;
    let s = run(&f, Some(&cal));
    assert_eq!((s.messages.read, s.messages.corrupt), (n - 1, 1));

    for case in [&g, &c, &l, &u, &sg, &f] {
        assert!(run(case, Some(&cal)).alerts.is_empty());
    }
}

/// A gap in the stream splits the data; nothing is bridged and no alert follows.
#[test]
fn a_gap_splits_segments() {
    let cal = calibration_455();
    let good = log(0.455, 7, 50.0, 0.0, None, MavlinkVersion::V2);
    let b = boundaries(&good);
    // drop 5 s of records in flight
    let (from, to) = (b.len() / 2, b.len() / 2 + 5 * 200 * 2);
    let mut cut = good[..b[from]].to_vec();
    cut.extend_from_slice(&good[b[to]..]);
    let s = run(&cut, Some(&cal));
    assert!(s.samples.rejected["gap"] >= 1, "{:?}", s.samples);
    assert!(s.alerts.is_empty());
    assert_eq!(s.status, FileStatus::Ok);
}

/// A payload picked up in a logged flight is reported after it, not before.
#[test]
fn payload_in_a_log_is_detected_after_the_step() {
    let cal = calibration_455();
    let step = PayloadStep {
        at_s: 20.0,
        kg: 0.127,
    };
    let s = run(
        &log(0.455, 8, 55.0, 0.0, Some(step), MavlinkVersion::V2),
        Some(&cal),
    );
    let takeoff = 5.0;
    assert!(
        s.alerts.iter().any(|a| a.text.starts_with("LAND NOW")),
        "{:?}",
        s.alerts
    );
    assert!(
        s.alerts.iter().all(|a| a.t_s > takeoff + step.at_s),
        "{:?}",
        s.alerts
    );
    let v1 = log(0.455, 8, 10.0, 0.0, None, MavlinkVersion::V1);
    let mut r = TlogReader::new(&v1[..]);
    while r.next_record().unwrap().is_some() {}
    assert_eq!(r.stats().corrupt, 0);
}
