//! `cargo run --release --example thrust_cal_real [-- DIR]`: on the real
//! flights of one vehicle (Quiver PT1 x4, Erle PXF x3, FSYR x8 x2 in
//! `../shared/data/real-flight-logs`), a calibration on each flight at a
//! nominal 1 kg and what it says of the vehicle's other flights: the
//! thrust channel's absolute mass (all the flight's blocks,
//! [`ThrustCalibration::log_mass`]) and the drag channel's (the fused
//! axes of its ratios through the calibration's laws), as ratios to the
//! calibration flight's mass with their sd, and the thrust calibrations'
//! scatter between flights. The flights carry no payload change; the
//! vehicle's mass between sessions is what the two channels are asked.
//! A test tool, not part of the shipped binary.

use massest::calibrate::Capture;
use massest::calibration::Calibration;
use massest::driver::Driver;
use massest::estimate::fuse::fuse;
use massest::estimate::thrust::{ThrustCalibration, ThrustConfig, ThrustTracker};
use massest::ingest::read_log;
use massest::sample::{Control, FlightSample, Input};
use massest::settings;
use std::path::{Path, PathBuf};

const GROUPS: [(&str, &[&str]); 3] = [
    (
        "Quiver PT1",
        &[
            "quiver-pt1_f001_00000087.BIN",
            "quiver-pt1_f002_00000090.BIN",
            "quiver-pt1_f006_00000108.BIN",
            "quiver-pt1_f006_00000130.BIN",
        ],
    ),
    (
        "Erle PXF",
        &[
            "erle-pxf_2014-11-10_103.BIN",
            "erle-pxf_2014-11-26_181.BIN",
            "erle-pxf_2014-12-05_218.BIN",
        ],
    ),
    (
        "FSYR x8",
        &[
            "fsyr-x8_log_61_2024-2-6-16-27-02.ulg",
            "fsyr-x8_log_123_2024-3-1-14-47-02.ulg",
        ],
    ),
];

/// One flight: its samples, its thrust calibration and its drag calibration at 1 kg.
struct Flight {
    name: String,
    samples: Vec<FlightSample>,
    thrust: Option<ThrustCalibration>,
    drag: Option<Calibration>,
}

fn read(path: &Path) -> anyhow::Result<Flight> {
    let cfg = settings::defaults();
    let ccfg = settings::calibrate(&cfg, None);
    let mut d = Driver::new(settings::driver(&cfg), None);
    d.feed(Input::Control(Control::CalibrationStart {
        mass_kg: 1.0,
        until_disarmed: false,
    }));
    let mut samples = Vec::new();
    read_log(std::fs::File::open(path)?, &ccfg.reader, |input| {
        if let Input::Sample(s) = &input {
            samples.push(*s);
        }
        d.feed(input);
    })?;
    let capture = d.take_capture().unwrap_or_else(|| Capture::new(1.0));
    let name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let drag = capture
        .ratios(&name, &ccfg)
        .and_then(|r| massest::calibrate::from_ratios(vec![r], &ccfg, 0))
        .ok();
    Ok(Flight {
        thrust: capture.thrust_calibration(),
        name,
        samples,
        drag,
    })
}

/// Flight `f`'s mass by the thrust calibration `cal`: `(m / m_cal, sd)`.
fn thrust_mass(cal: ThrustCalibration, f: &Flight) -> Option<(f64, f64)> {
    let mut t = ThrustTracker::with_calibration(ThrustConfig::default(), cal).ok()?;
    for s in &f.samples {
        t.push(s);
    }
    let own = t.calibration(1.0).ok()?;
    let g = cal.log_mass(&t.params(), &own.point, own.mean_var);
    Some((g.mean.exp(), g.mean.exp() * g.sd()))
}

/// Flight `f`'s mass by the drag calibration `cal`: `(m / m_cal, sd)`.
fn drag_mass(cal: &Calibration, f: &Flight) -> Option<(f64, f64)> {
    let own = f.drag.as_ref()?;
    let masses: Vec<_> = cal
        .axes
        .iter()
        .filter_map(|(axis, c)| {
            let [a, sd] = *own.sources.first()?.ratio.get(axis)?;
            c.law.mass(a, sd * sd).ok()
        })
        .collect();
    fuse(&masses).map(|m| (m.mass, m.sd()))
}

fn show(v: Option<(f64, f64)>) -> String {
    v.map_or_else(
        || "none".into(),
        |(m, s)| format!("{:+.1} % (+-{:.1})", 100.0 * (m - 1.0), 100.0 * s),
    )
}

fn main() -> anyhow::Result<()> {
    let dir = std::env::args().nth(1).map_or_else(
        || PathBuf::from("../shared/data/real-flight-logs"),
        PathBuf::from,
    );
    for (vehicle, files) in GROUPS {
        let flights = files
            .iter()
            .map(|f| read(&dir.join(f)))
            .collect::<anyhow::Result<Vec<_>>>()?;
        println!("{vehicle}:");
        for f in &flights {
            let t = f.thrust.map_or_else(
                || "no thrust calibration".into(),
                |c| {
                    format!(
                        "thrust: {} blocks, beta {:.2}, exponent {:.2}, within sd {:.2} %",
                        c.blocks,
                        c.params.beta,
                        c.params.exponent,
                        100.0 * c.mean_var.sqrt()
                    )
                },
            );
            println!("  {}: {t}", f.name);
        }
        let cals: Vec<ThrustCalibration> = flights.iter().filter_map(|f| f.thrust).collect();
        if let Some(all) = ThrustCalibration::combine(&cals) {
            println!(
                "  all {} flights combined: pooled between-flight sd {:.2} % (prior {:.1} %)",
                all.flights,
                100.0 * all.between_var.sqrt(),
                100.0 * massest::estimate::thrust::calibration::BETWEEN_FLIGHT_PRIOR_SD
            );
        }
        for (i, c) in flights.iter().enumerate() {
            for (j, f) in flights.iter().enumerate().filter(|(j, _)| *j != i) {
                let thrust = c.thrust.and_then(|cal| thrust_mass(cal, f));
                let drag = c.drag.as_ref().and_then(|cal| drag_mass(cal, f));
                println!(
                    "  calibrated on {} -> {}: thrust {}, drag {}",
                    flights[i].name,
                    flights[j].name,
                    show(thrust),
                    show(drag)
                );
            }
        }
    }
    Ok(())
}
