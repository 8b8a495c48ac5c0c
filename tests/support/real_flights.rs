//! The sixteen real flights of the shared data (`../shared/data/real-flight-logs/`,
//! not committed; a missing file fails), and what the tests that replay them share.

use massest::calibration::Calibration;
use massest::logs::simulated::write_flight;
use massest::mavlink::flight_log::LogOptions;
use massest::replay::{ReplayConfig, Summary, replay};
use massest::settings;
use massest::sim::{Scenario, simulate};
use std::path::PathBuf;

pub fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/real-flight-logs")
}

/// The logs' file names, sorted (the folder's README left out).
pub fn names() -> Vec<String> {
    let mut n: Vec<String> = std::fs::read_dir(dir())
        .unwrap_or_else(|e| panic!("{}: {e} (the shared real flight logs)", dir().display()))
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n != "README.md")
        .collect();
    n.sort();
    n
}

/// One log replayed whole.
pub fn run(name: &str, cfg: &ReplayConfig, cal: Option<&Calibration>) -> Summary {
    let path = dir().join(name);
    let bytes = std::fs::read(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (the shared real flight logs)", path.display()));
    replay(&bytes[..], name, cfg, cal, |_| {}).unwrap()
}

/// A drag calibration from a simulated 455 g flight (the paper's vehicle,
/// both axes).
pub fn simulated_calibration() -> Calibration {
    let mut s = Scenario::paper(0.455, 1).with_duration(30.0);
    s.pitch = true;
    let mut bytes = Vec::new();
    write_flight(&mut bytes, &s, &simulate(&s), &LogOptions::default()).unwrap();
    let d = settings::defaults();
    massest::calibrate_logs::calibrate(
        vec![("ref".to_string(), 0.455, &bytes[..])],
        &settings::calibrate(&d, None),
        &settings::driver(&d),
        0,
    )
    .unwrap()
}
