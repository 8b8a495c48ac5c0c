//! Every valid configuration runs, every invalid one is refused at load:
//! the TOML comments state the ranges of `massest::config::keys` (one
//! declaration), every configuration drawn inside the ranges and rules
//! builds a pipeline at every accepted IMU rate, and every documented range
//! end, alone in a config file, either estimates on a simulated flight or
//! is refused at load naming the key.

#[path = "support/daemon_log.rs"]
mod daemon_log;

use daemon_log::DaemonLog;
use massest::calibration::Calibration;
use massest::config::keys::{self, End, KEYS};
use massest::config::{Config, DEFAULTS_TOML};
use massest::driver::Driver;
use massest::logs::simulated::write_flight;
use massest::mavlink::flight_log::LogOptions;
use massest::pipeline::Pipeline;
use massest::replay::FileStatus;
use massest::sample::Input;
use massest::settings;
use massest::sim::{Scenario, simulate};
use proptest::prelude::*;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// `section.key` to the range text of its comment (`# unit, [lo, hi]: ...`,
/// the first line of the comment block above the key), for every
/// numeric key of the embedded file.
fn commented_ranges() -> BTreeMap<String, (String, String)> {
    let mut section = String::new();
    let mut block: Vec<&str> = Vec::new();
    let mut out = BTreeMap::new();
    for line in DEFAULTS_TOML.lines().map(str::trim) {
        if line.starts_with('[') {
            section = line.trim_matches(|c| c == '[' || c == ']').to_string();
            block.clear();
        } else if let Some(c) = line.strip_prefix('#') {
            block.push(c.trim());
        } else if let Some((k, v)) = line.split_once(" = ") {
            let numeric = v.parse::<f64>().is_ok();
            if numeric {
                let first = block.first().copied().unwrap_or("");
                let head = first.split_once(": ").map_or("", |(h, _)| h);
                let (unit, range) = head.split_once(", ").unwrap_or(("", head));
                out.insert(
                    format!("{section}.{k}"),
                    (unit.to_string(), range.to_string()),
                );
            }
            block.clear();
        }
    }
    out
}

#[test]
fn the_toml_comments_state_the_declared_ranges() {
    let commented = commented_ranges();
    assert_eq!(commented.len(), KEYS.len(), "{commented:?}");
    for k in &KEYS {
        let (unit, range) = commented
            .get(k.name)
            .unwrap_or_else(|| panic!("{} is not a numeric key of the file", k.name));
        assert_eq!(range, &k.range_text(), "{}: the comment's range", k.name);
        assert_eq!(unit, k.unit, "{}: the comment's unit", k.name);
    }
}

#[test]
fn every_rule_bounds_a_key_of_the_table_and_the_defaults_keep_them() {
    for r in keys::rules() {
        assert!(keys::key(r.key).is_some(), "{}", r.key);
    }
    Config::embedded().validate().unwrap();
}

/// A configuration drawn key by key: each value at `u` in [0, 1] of what
/// the range and the rules allow given the keys before it (0 and 1 are
/// the ends; an open end is approached, not taken).
fn drawn(us: &[f64]) -> Config {
    let mut c = Config::embedded();
    for (k, &u) in KEYS.iter().zip(us) {
        let (lo, hi) = keys::allowed(k, &c);
        let (a, b) = (lo.value(), hi.value());
        let u = match (lo, hi) {
            (End::Open(_), _) if u == 0.0 => 1e-6,
            (_, End::Open(_)) if u == 1.0 => 1.0 - 1e-6,
            _ => u,
        };
        let mut v = a + u * (b - a);
        if k.integer {
            v = v.round();
            if !k.contains(v) || v < a {
                v = a.ceil();
            }
        }
        (k.set)(&mut c, v);
    }
    c
}

/// The IMU rates a configuration accepts: both ends and between.
fn rates(c: &Config) -> [f64; 3] {
    let (lo, hi) = (c.input.min_rate_hz, c.input.max_rate_hz);
    [lo, (lo * hi).sqrt(), hi]
}

fn a_flight_sample() -> massest::sample::FlightSample {
    simulate(&Scenario::paper(0.455, 1).with_duration(0.1)).samples()[0]
}

fn ends_and_between() -> impl Strategy<Value = f64> {
    prop_oneof![Just(0.0), Just(1.0), 0.0..=1.0f64]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// GIVEN any configuration inside every range and rule (ends included)
    /// WHEN validated and its pipeline built at the slowest, a middle and
    /// the fastest accepted IMU rate, directly and by the driver on its
    /// first sample THEN each builds.
    #[test]
    fn every_valid_configuration_builds_a_pipeline(
        us in prop::collection::vec(ends_and_between(), KEYS.len())
    ) {
        let c = drawn(&us);
        prop_assert!(c.validate().is_ok(), "{:?}: {:?}", c, c.validate());
        for hz in rates(&c) {
            let ts = 1.0 / hz;
            let p = Pipeline::new(settings::pipeline(&c), ts, 2, None);
            prop_assert!(p.is_ok(), "{} Hz: {:?}\n{:?}", hz, p.err(), c.estimator);
            let mut d = Driver::new(settings::driver(&c), None);
            let mut s = a_flight_sample();
            s.period_s = ts;
            d.feed(Input::Sample(s)).for_each(drop);
            prop_assert!(d.setup_error().is_none(), "{} Hz: {:?}", hz, d.setup_error());
            prop_assert!(d.pipeline().is_some());
        }
    }
}

/// Keys whose range ends select data the simulated flight does not carry
/// (an RC channel it leaves centred): a valid configuration, but nothing
/// to estimate from. For these the replay must still run its pipeline (no
/// setup error), whatever it finds.
const NO_DATA_AT_SOME_ENDS: [&str; 2] = ["input.rc_roll_channel", "input.rc_pitch_channel"];

/// The text of a config file setting `key` alone.
fn file_with(key: &str, value: f64) -> String {
    let (section, k) = key.split_once('.').unwrap();
    let k_ = keys::key(key).unwrap();
    let v = if k_.integer {
        format!("{}", value as i64)
    } else {
        format!("{value:?}")
    };
    format!("[{section}]\n{k} = {v}\n")
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("massest-ranges-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn calibration() -> Calibration {
    let cfg = Config::embedded();
    massest::calibrate::calibrate_samples(
        "cal",
        0.455,
        simulate(&Scenario::paper(0.455, 7)).samples(),
        &settings::calibrate(&cfg, None),
        0,
    )
    .unwrap()
}

/// A short simulated flight as a vehicle so configured would log it: an
/// IMU rate it accepts, its system id, ground time enough for its bias.
fn flight_for(c: &Config) -> Vec<u8> {
    let hz = 200.0f64.clamp(c.input.min_rate_hz, c.input.max_rate_hz);
    let airborne = 1.5 * c.estimator.min_segment_s + 10.0;
    let s = Scenario::paper(0.455, 8)
        .with_duration(airborne)
        .with_rate(hz);
    let opts = LogOptions {
        ground_s: (c.input.bias_min_samples as f64 / hz + 1.0).max(5.0),
        system_id: c.vehicle.system_id.max(1),
        ..LogOptions::default()
    };
    let mut tlog = Vec::new();
    write_flight(&mut tlog, &s, &simulate(&s), &opts).unwrap();
    tlog
}

/// GIVEN each documented range end of each numeric key, alone in a config
/// file WHEN loaded as the binary loads it THEN a closed end either
/// replays a short simulated flight to a mass (status ok) or is refused
/// naming the key, and an open end is refused naming the key.
#[test]
fn every_range_end_alone_estimates_or_is_refused_naming_the_key() {
    let dir = temp("ends");
    let cal = calibration();
    let mut flights: BTreeMap<String, Vec<u8>> = BTreeMap::new();
    let (mut estimated, mut refused) = (0, 0);
    for k in &KEYS {
        for end in [k.lo, k.hi] {
            let path = dir.join("one.toml");
            std::fs::write(&path, file_with(k.name, end.value())).unwrap();
            let loaded = Config::load(Some(&path));
            let c = match (end, loaded) {
                (End::Open(v), Ok(_)) => panic!("{} = {v}: an open end was accepted", k.name),
                (_, Err(e)) => {
                    let e = e.to_string();
                    assert!(e.contains(k.name), "{} = {}: {e}", k.name, end.value());
                    refused += 1;
                    continue;
                }
                (End::Closed(_), Ok(c)) => c,
            };
            // one flight per distinct need (rate, duration, ground, id)
            let need = format!(
                "{} {} {} {} {}",
                c.input.min_rate_hz,
                c.input.max_rate_hz,
                c.estimator.min_segment_s,
                c.input.bias_min_samples,
                c.vehicle.system_id
            );
            let tlog = flights.entry(need).or_insert_with(|| flight_for(&c));
            let summary = massest::replay::replay(
                &tlog[..],
                "ends.tlog",
                &settings::replay(&c),
                Some(&cal),
                |_| {},
            )
            .unwrap();
            let what = format!(
                "{} = {}: {} {}",
                k.name,
                end.value(),
                summary.status,
                summary.note
            );
            assert_ne!(summary.status, FileStatus::Error, "{what}");
            if NO_DATA_AT_SOME_ENDS.contains(&k.name) {
                continue;
            }
            assert_eq!(summary.status, FileStatus::Ok, "{what}");
            estimated += 1;
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
    eprintln!("{estimated} range ends estimated, {refused} refused");
    assert!(
        estimated >= 40 && refused >= 5,
        "{estimated} estimated, {refused} refused"
    );
}

/// GIVEN each numeric key just outside each end of its range (1 % of
/// the range, at least one whole step for an integer key), alone in a
/// config file WHEN loaded THEN refused, naming the key.
#[test]
fn every_value_beyond_a_range_end_is_refused_naming_the_key() {
    let dir = temp("beyond");
    let path = dir.join("one.toml");
    for k in &KEYS {
        let (lo, hi) = (k.lo.value(), k.hi.value());
        let step = if k.integer { 1.0 } else { 0.01 * (hi - lo) };
        for v in [lo - step, hi + step] {
            std::fs::write(&path, file_with(k.name, v)).unwrap();
            let e = Config::load(Some(&path))
                .err()
                .unwrap_or_else(|| panic!("{} = {v} was accepted", k.name))
                .to_string();
            let short = k.name.split_once('.').unwrap().1;
            assert!(e.contains(short), "{} = {v}: {e}", k.name);
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// GIVEN `min_segment_s = 5` (inside its range, below 8 blocks) WHEN each
/// command that loads a configuration starts on it THEN it exits 2 naming
/// the key and the rule, `massest run` included: the daemon never starts
/// on a configuration its pipeline would refuse.
#[test]
fn a_configuration_the_pipeline_would_refuse_exits_2_in_every_command() {
    let dir = temp("cli");
    let cfg = dir.join("short.toml");
    std::fs::write(&cfg, "[estimator]\nmin_segment_s = 5\n").unwrap();
    let cfg_s = cfg.to_str().unwrap();
    let tlog = dir.join("f.tlog");
    std::fs::write(&tlog, flight_for(&Config::embedded())).unwrap();
    let tlog_s = tlog.to_str().unwrap();
    let flight = format!("{tlog_s}:0.455");
    let runs: [Vec<&str>; 3] = [
        vec!["replay", "--config", cfg_s, tlog_s],
        vec!["run", "--config", cfg_s, "--connect", "udpin:127.0.0.1:0"],
        vec!["calibrate", "--config", cfg_s, "--flight", &flight],
    ];
    // the environment goes through the same check (the demo loads no file)
    let env = [("MASSEST__ESTIMATOR__MIN_SEGMENT_S", "5")];
    let all = runs
        .iter()
        .map(|a| (&a[..], &[][..]))
        .chain([(&["demo"][..], &env[..])]);
    for (args, env) in all {
        // a daemon that started would run on: it must end by itself, refused
        let mut p = DaemonLog::start(args, env);
        let code = p.ended();
        assert_eq!(code.code(), Some(2), "{args:?}: {}", p.text());
        assert!(
            p.text()
                .contains("estimator.min_segment_s: 5 must be >= 8 x estimator.solve_every_s"),
            "{args:?}: {}",
            p.text()
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
