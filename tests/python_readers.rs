//! The logs massest writes are no private dialect: a simulated flight as a
//! ULog file reads the same in pyulog (PX4's own reader), and as a
//! DataFlash log the same in pymavlink's DFReader, record for record and
//! value for value. The readers come from PyPI into a virtual environment
//! (`MASSEST_PYTHON` names a Python that has them, as `.ci/run` sets it);
//! where no Python 3 is on the machine the test says so and skips.

use massest::logs::simulated::{write_dataflash, write_ulog};
use massest::logs::ulog::{Item, UlogReader};
use massest::mavlink::flight_log::LogOptions;
use massest::sim::{PayloadStep, Scenario, simulate};
use std::path::{Path, PathBuf};
use std::process::Command;

const PACKAGES: [&str; 2] = ["pyulog==1.3.0", "pymavlink==2.4.50"];

fn has(python: &Path) -> bool {
    Command::new(python)
        .args(["-c", "import pyulog, pymavlink"])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// A Python with pyulog and pymavlink, made once for the tests here.
fn python() -> Option<PathBuf> {
    static PY: std::sync::OnceLock<Option<PathBuf>> = std::sync::OnceLock::new();
    PY.get_or_init(find_or_make_python).clone()
}

/// `MASSEST_PYTHON`, else a venv made in the target directory; None (skip)
/// only where there is no Python 3.
fn find_or_make_python() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("MASSEST_PYTHON") {
        let p = PathBuf::from(p);
        assert!(
            has(&p),
            "MASSEST_PYTHON={} lacks pyulog or pymavlink",
            p.display()
        );
        return Some(p);
    }
    let venv = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("pyreaders");
    let py = venv.join("bin/python");
    if has(&py) {
        return Some(py);
    }
    if Command::new("python3").arg("--version").output().is_err() {
        eprintln!(
            "skipped: no python3 on this machine, so pyulog and pymavlink cannot check the writers"
        );
        return None;
    }
    let ok = Command::new("python3")
        .args(["-m", "venv"])
        .arg(&venv)
        .status()
        .is_ok_and(|s| s.success());
    assert!(ok, "python3 -m venv {} failed", venv.display());
    let out = Command::new(&py)
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
        ])
        .args(PACKAGES)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "pip install {PACKAGES:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(py)
}

fn read_with(py: &Path, kind: &str, file: &Path) -> serde_json::Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/read_onboard.py");
    let out = Command::new(py)
        .arg(script)
        .arg(kind)
        .arg(file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn flight() -> (Scenario, massest::sim::Flight) {
    let mut s = Scenario::paper(0.51, 3).with_duration(20.0);
    s.pitch = true;
    s.payload = Some(PayloadStep {
        at_s: 10.0,
        kg: 0.05,
    });
    let f = simulate(&s);
    (s, f)
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6 * (1.0 + b.abs())
}

#[test]
fn pyulog_reads_the_ulog_massest_writes_as_massest_does() {
    let Some(py) = python() else { return };
    let (s, f) = flight();
    let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("sim.ulg");
    write_ulog(
        std::fs::File::create(&path).unwrap(),
        &s,
        &f,
        &LogOptions::default(),
    )
    .unwrap();
    let theirs = read_with(&py, "ulog", &path);
    let mut r = UlogReader::new(std::fs::File::open(&path).unwrap()).unwrap();
    let mut imu = Vec::new();
    while let Some(item) = r.next_item().unwrap() {
        if let Item::Data {
            sub, payload, t_us, ..
        } = item
        {
            if sub.name == "sensor_combined" {
                let l = &sub.layout;
                let g = |n: &str| l.field(n).unwrap().get(payload).unwrap();
                imu.push(vec![
                    t_us as f64,
                    g("gyro_rad[0]"),
                    g("gyro_rad[1]"),
                    g("gyro_rad[2]"),
                    g("accelerometer_m_s2[0]"),
                    g("accelerometer_m_s2[1]"),
                    g("accelerometer_m_s2[2]"),
                ]);
            }
        }
    }
    let ours = r.stats();
    let topics: std::collections::BTreeMap<String, u64> =
        serde_json::from_value(theirs["topics"].clone()).unwrap();
    assert_eq!(ours.by_type, topics);
    assert_eq!(theirs["corrupt"], false);
    assert_eq!(theirs["dropouts"], 0);
    let d = (r.last_us - r.start_us) as f64 * 1e-6;
    assert!(close(d, theirs["duration_s"].as_f64().unwrap()), "{d}");
    let rows = theirs["imu"].as_array().unwrap();
    for (row, ours) in rows.iter().zip([&imu[0], imu.last().unwrap()]) {
        for (a, b) in row.as_array().unwrap().iter().zip(ours) {
            assert!(close(*b, a.as_f64().unwrap()), "{row:?} vs {ours:?}");
        }
    }
}

#[test]
fn pymavlink_reads_the_dataflash_log_massest_writes_as_massest_does() {
    let Some(py) = python() else { return };
    let (s, f) = flight();
    let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("sim.bin");
    write_dataflash(
        std::fs::File::create(&path).unwrap(),
        &s,
        &f,
        &LogOptions::default(),
    )
    .unwrap();
    let theirs = read_with(&py, "dataflash", &path);
    let mut r = massest::logs::dataflash::DataFlashReader::new(std::fs::File::open(&path).unwrap());
    let mut imu = Vec::new();
    while let Some(item) = r.next_item().unwrap() {
        if let massest::logs::dataflash::Item::Record { fmt, payload } = item {
            if fmt.name == "IMU" {
                let g = |n: &str| {
                    let (o, c) = fmt.field(n).unwrap();
                    c.value(&payload[o..]).unwrap()
                };
                imu.push(["TimeUS", "GyrX", "GyrY", "GyrZ", "AccX", "AccY", "AccZ"].map(g));
            }
        }
    }
    let counts: std::collections::BTreeMap<String, u64> =
        serde_json::from_value(theirs["counts"].clone()).unwrap();
    assert_eq!(r.stats().by_type, counts);
    assert_eq!(r.stats().corrupt, 0);
    let rows = theirs["imu"].as_array().unwrap();
    for (row, ours) in rows.iter().zip([&imu[0], imu.last().unwrap()]) {
        for (a, b) in row.as_array().unwrap().iter().zip(ours) {
            assert!(close(*b, a.as_f64().unwrap()), "{row:?} vs {ours:?}");
        }
    }
}
