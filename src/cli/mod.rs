//! Command-line definitions and dispatch.

mod calibrate;
mod demo;
mod mc;
mod plot;
mod replay;
mod run;
mod settings;
mod simulate;
mod usage;

pub use usage::UsageError;

use clap::{Parser, Subcommand};

/// In-flight mass estimation of a multicopter from IMU data and pilot commands.
#[derive(Debug, Parser)]
#[command(name = "massest", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The daemon: talks MAVLink to a vehicle or SITL, estimates, publishes.
    #[command(allow_negative_numbers = true)]
    Run(run::Args),
    /// The paper's Monte Carlo: Tables III to VI for every method.
    #[command(allow_negative_numbers = true)]
    Mc(mc::Args),
    /// Writes a simulated flight (the paper scenario) as a tlog, truth in FILE.tlog.json.
    #[command(allow_negative_numbers = true)]
    Simulate(simulate::Args),
    /// Flights of known mass give the drag coefficient per axis (and the
    /// drag exponent from two or more masses); writes the calibration.
    #[command(allow_negative_numbers = true)]
    Calibrate(calibrate::Args),
    /// The daemon's estimation pipeline over logs, as fast as possible.
    #[command(allow_negative_numbers = true)]
    Replay(replay::Args),
    /// The embedded default: the daemon on loopback with a simulated vehicle
    /// that flies a calibration flight, then picks up a payload.
    #[command(allow_negative_numbers = true)]
    Demo(demo::Args),
}

impl Cli {
    /// The log level where `RUST_LOG` does not say: the daemon tells what it
    /// does; the demo prints what a ground station sees, so only errors.
    pub fn default_log_level(&self) -> &'static str {
        match self.command {
            Command::Demo(_) => "error",
            Command::Run(_) => "info",
            _ => "warn",
        }
    }
}

/// Runs one command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Run(a) => run::run(a),
        Command::Mc(a) => mc::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::Replay(a) => replay::run(a),
        Command::Demo(a) => demo::run(a),
    }
}
