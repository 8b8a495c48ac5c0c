//! `cargo run --release --example thrust_inflow -- [LOG...]`: every block
//! the thrust channel's tracker takes from each log (by default the
//! sixteen real flights), as CSV on standard output: the block's time,
//! `ln cbar`, `ln(V / V_ref)`, `ln f_z`, the measured climb rate (empty
//! where the log has none), the learned slope, exponent and inflow, `y`
//! and whether a change was decided. What the residual of `y` looks like
//! against the measured climb rate (docs/thrust.md, "The measured climb
//! rate"): a regression of it is done on this table, outside the crate.

#[path = "common/real_logs.rs"]
mod real_logs;
#[path = "common/thrust_cfg.rs"]
mod thrust_cfg;
use massest::estimate::thrust::{ThrustConfig, ThrustTracker};
use massest::ingest::read_log;
use massest::sample::{FlightSample, Input};
use massest::settings;
use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let mut files: Vec<PathBuf> = std::env::args().skip(1).map(PathBuf::from).collect();
    if files.is_empty() {
        files = real_logs::real_logs()?;
    }
    let c = settings::defaults();
    let reader = settings::reader(&c);
    let v_ref = ThrustConfig::default().curve.voltage_ref_v;
    println!("file,seg,end_s,x1,x2,z,climb,beta,p,k,y,change,ax,ay,rate");
    for path in files {
        let bytes = std::fs::read(&path)?;
        let mut samples: Vec<FlightSample> = Vec::new();
        read_log(&bytes[..], &reader, |i| {
            if let Input::Sample(s) = i {
                samples.extend(s.with_fill());
            }
        })?;
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut t = ThrustTracker::new(thrust_cfg::config()?)?;
        let mut seg = 0usize;
        let (mut ax, mut ay, mut rate, mut n) = (0.0, 0.0, 0.0f64, 0.0);
        for s in &samples {
            seg += usize::from(s.new_segment);
            ax += s.axes[0].accel;
            ay += s.axes[1].accel;
            rate = s.axes.iter().fold(rate, |m, a| m.max(a.gyro.abs()));
            n += 1.0;
            let Some(o) = t.push(s) else { continue };
            let (mx, my, mr) = (ax / n, ay / n, rate);
            (ax, ay, rate, n) = (0.0, 0.0, 0.0, 0.0);
            let b = &o.block;
            let x2 = b.voltage_v.map_or(f64::NAN, |v| (v / v_ref).ln());
            let climb = b.climb_m_s.map_or(String::new(), |w| format!("{w:.3}"));
            println!(
                "{name},{seg},{:.2},{:.5},{:.5},{:.5},{climb},{:.4},{:.4},{:.4},{:.5},{},{mx:.3},{my:.3},{mr:.3}",
                b.end_s,
                b.share.ln(),
                x2,
                b.specific_force.ln(),
                o.params.beta,
                o.params.exponent,
                o.params.inflow,
                o.y,
                u8::from(o.change.is_some())
            );
        }
    }
    Ok(())
}
