//! Faults: a process killed with SIGKILL at random points while it writes
//! calibrations leaves the old file or the new one, never a mix; a state
//! directory that cannot be written keeps the daemon's estimator running
//! on the calibration in memory, saying why it could not save; a flood of
//! samples during a calibration flight drops samples (each counted) but
//! never the calibration's start or end, so the flight is still
//! calibrated and saved.

use massest::calibration::{AXES, AxisCalibration, Calibration, FORMAT, VERSION};
use massest::daemon::estimator::{self, EstimatorEvent, EstimatorSetup, NextDecision};
use massest::daemon::mailbox::{Mailbox, Timed};
use massest::drag_law::{DragLaw, ReferenceFlight};
use massest::sample::Control;
use massest::sample::FlightSample;
use massest::sim::{Scenario, simulate};
use std::process::Command;
use std::sync::Arc;

fn calibration(lambda_scale: f64) -> Calibration {
    let law = DragLaw::from_one(
        ReferenceFlight {
            mass: 0.455,
            a: 0.79 * lambda_scale,
            var_a: 1e-4,
        },
        0.0,
    )
    .unwrap();
    let axis = AxisCalibration {
        lambda_ns_m: law.lambda_ref,
        lambda_sd: 0.004,
        law,
    };
    Calibration {
        format: FORMAT.into(),
        version: VERSION,
        created_unix_s: 0,
        // a long source list makes each write take several system calls
        sources: (0..200)
            .map(|i| massest::calibration::Source {
                file: format!("flight-{i}-{lambda_scale}"),
                mass_kg: 0.455,
                ratio: Default::default(),
                samples: i,
            })
            .collect(),
        reference_mass_kg: 0.455,
        sample_rate_hz: 200.0,
        gamma: 0.0,
        gamma_sd: 0.0,
        gamma_fitted: false,
        axes: AXES.iter().map(|a| (a.to_string(), axis.clone())).collect(),
        thrust: None,
    }
}

/// Not a test on its own: the child of `sigkill_while_saving_leaves_old_or_new`.
#[test]
fn child_writer_loop() {
    let Ok(path) = std::env::var("MASSEST_FAULT_CHILD") else {
        return;
    };
    let (a, b) = (calibration(1.0), calibration(1.1));
    for n in 1u64.. {
        a.save(std::path::Path::new(&path)).unwrap();
        b.save(std::path::Path::new(&path)).unwrap();
        // the parent kills after the n-th pair: its event, not a guess at time
        println!("saved {n}");
    }
}

#[test]
fn sigkill_while_saving_leaves_old_or_new() {
    let dir = std::env::temp_dir().join(format!("massest-kill-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("calibration.json");
    let (a, b) = (calibration(1.0), calibration(1.1));
    a.save(&path).unwrap();
    let exe = std::env::current_exe().unwrap();
    let mut seen_b = false;
    for i in 0..40u64 {
        let mut child = Command::new(&exe)
            .args([
                "--exact",
                "child_writer_loop",
                "--nocapture",
                "--test-threads=1",
            ])
            .env("MASSEST_FAULT_CHILD", &path)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // the kill point: after the child said it saved 1 to 5 pairs (a
        // different count each time); it goes on writing while the signal
        // is on its way, so the kill lands anywhere in a later save
        let pairs = 1 + i % 5;
        let out = std::io::BufReader::new(child.stdout.take().unwrap());
        let said = std::io::BufRead::lines(out)
            .map_while(Result::ok)
            .filter(|l| l.starts_with("saved "))
            .take(pairs as usize)
            .count();
        assert_eq!(
            said as u64, pairs,
            "kill {i}: the child ended before saving"
        );
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        let now = Calibration::load(&path).unwrap_or_else(|e| panic!("kill {i}: {e}"));
        assert!(now == a || now == b, "kill {i}: a mix");
        seen_b |= now == b;
    }
    assert!(seen_b, "the child did get to write");
    std::fs::remove_dir_all(&dir).ok();
}

fn samples(s: &Scenario) -> Vec<FlightSample> {
    simulate(s).samples()
}

/// `samples` handed over as the session does, in batches of one second.
fn push_flight(m: &Mailbox, samples: Vec<FlightSample>) {
    let now = std::time::Instant::now();
    let timed: Vec<Timed> = samples.into_iter().map(|s| (s, now)).collect();
    for b in timed.chunks(200) {
        m.push_samples(b.to_vec());
    }
}

fn estimator_thread(
    m: &Arc<Mailbox>,
    path: &std::path::Path,
) -> (
    std::thread::JoinHandle<()>,
    tokio::sync::mpsc::UnboundedReceiver<EstimatorEvent>,
) {
    let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
    let cfg = massest::settings::defaults();
    let setup = EstimatorSetup {
        driver: massest::settings::driver(&cfg),
        calibration: None,
        calibration_path: Some(path.to_path_buf()),
    };
    let (m, n) = (m.clone(), Arc::new(NextDecision::new()));
    (
        std::thread::spawn(move || estimator::run(m, n, tx, setup)),
        rx,
    )
}

fn calibration_flight() -> Scenario {
    let mut cal = Scenario::paper(0.455, 3);
    cal.pitch = true;
    cal
}

const START: Control = Control::CalibrationStart {
    mass_kg: 0.455,
    until_disarmed: true,
};

#[test]
fn unwritable_state_keeps_the_calibration_in_memory() {
    let mailbox = Arc::new(Mailbox::new(1 << 16));
    let (worker, mut rx) = estimator_thread(
        &mailbox,
        std::path::Path::new("/proc/self/no-such-dir/calibration.json"),
    );
    mailbox.push_control(START);
    push_flight(&mailbox, samples(&calibration_flight()));
    mailbox.push_control(Control::Disarmed { unix_s: 1 });
    let mut s2 = Scenario::paper(0.455, 4).with_duration(20.0);
    s2.pitch = true;
    push_flight(&mailbox, samples(&s2));
    mailbox.stop();
    worker.join().unwrap();
    let mut texts = Vec::new();
    let mut masses = Vec::new();
    while let Ok(ev) = rx.try_recv() {
        match ev {
            EstimatorEvent::Text(_, t) => texts.push(t),
            EstimatorEvent::Output(o, _) => masses.extend(o.mass),
        }
    }
    assert!(
        texts.iter().any(|t| t.starts_with("Calibrated")),
        "{texts:?}"
    );
    assert!(
        texts.iter().any(|t| t.starts_with("Calibration not saved")),
        "{texts:?}"
    );
    let last = masses
        .last()
        .expect("the next flight has a mass from the calibration in memory");
    assert!((last.mass - 0.455).abs() < 4.0 * last.sd(), "{last:?}");
    assert_eq!(mailbox.dropped(), 0);
}

/// GIVEN a calibration flight announced, then flooded into a mailbox of
/// 40 s of samples while the estimator is stalled (the whole 55 s flight
/// and its disarm queued before the thread runs) WHEN the estimator runs
/// THEN the oldest 15 s are dropped, each sample counted once, and the
/// announcement and the disarm are not: the flight is calibrated on the
/// 40 s left, and the file is saved.
#[test]
fn flooded_calibration_flight_is_still_calibrated_and_saved() {
    let dir = std::env::temp_dir().join(format!("massest-flood-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("calibration.json");
    let capacity = 8000;
    let mailbox = Arc::new(Mailbox::new(capacity));
    mailbox.push_control(START);
    let flight = samples(&calibration_flight());
    let n = flight.len();
    push_flight(&mailbox, flight);
    mailbox.push_control(Control::Disarmed {
        unix_s: 1_765_000_000,
    });
    mailbox.stop();
    assert_eq!(mailbox.dropped(), (n - capacity) as u64);
    let (worker, mut rx) = estimator_thread(&mailbox, &path);
    worker.join().unwrap();
    let mut texts = Vec::new();
    while let Ok(ev) = rx.try_recv() {
        if let EstimatorEvent::Text(_, t) = ev {
            texts.push(t);
        }
    }
    assert!(
        texts
            .iter()
            .any(|t| t.starts_with("Calibration flight at 0.455")),
        "{texts:?}"
    );
    assert!(
        texts.iter().any(|t| t.starts_with("Calibrated")),
        "{texts:?}"
    );
    let saved = Calibration::load(&path).expect("the calibration was saved");
    assert_eq!(saved.sources[0].samples, capacity as u64);
    assert_eq!(saved.created_unix_s, 1_765_000_000);
    let roll = saved.axes["roll"].law;
    let truth = calibration_flight().lambda1 / 0.455;
    let a = roll.ratio_at(0.455);
    assert!((a - truth).abs() < 0.1 * truth, "{a} vs {truth}");
    std::fs::remove_dir_all(&dir).ok();
}
