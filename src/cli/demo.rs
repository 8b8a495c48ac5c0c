//! `massest demo`: the embedded default, with no drone ([`massest::demo`]
//! runs it; this prints what the ground station sees and the end line).

use super::settings;
use super::usage::UsageError;
use anyhow::Context;
use massest::demo::{DemoOptions, PAYLOAD};
use std::sync::Arc;

/// `massest demo` flags.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Speed-up of the simulated vehicle over real time, (0, 200]: the
    /// frames go over real loopback UDP, and faster than that they overflow
    /// the socket buffer and are lost.
    #[arg(long, default_value_t = 20.0)]
    pub speed: f64,
    /// Seed of the simulated flights.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Run the daemon with the thrust channel off, as on a real vehicle by
    /// default: the drag channel decides alone (the simulated vehicle still
    /// streams its motor outputs).
    #[arg(long)]
    pub no_thrust: bool,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if !(a.speed.is_finite() && a.speed > 0.0 && a.speed <= 200.0) {
        return Err(UsageError(format!(
            "--speed {}: must be in (0, 200] (times real time)",
            a.speed
        ))
        .into());
    }
    let cfg = settings::load(None)?;
    let opts = DemoOptions {
        speed: a.speed,
        seed: a.seed,
        thrust: !a.no_thrust,
        print: Arc::new(|line| println!("{line}")),
    };
    let r = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("starting the runtime")?
        .block_on(massest::demo::run(cfg, opts))?;
    println!(
        "\nend: the daemon received {} frames, used {} samples, dropped {} from its queue, published {} alert(s) (payload {:+.3} kg at {:.0} s)",
        r.daemon.messages,
        r.daemon.samples,
        r.daemon.queue_drops,
        r.alerts,
        PAYLOAD.kg,
        PAYLOAD.at_s
    );
    Ok(())
}
