//! The `massest` binary: parses the command line, validates at the edge and
//! maps each command onto library calls. Exit status: 0 success, 2 bad
//! usage or configuration, 1 any other failure (one-line cause on stderr).

mod cli;

use clap::Parser;
use std::io::IsTerminal;
use std::process::ExitCode;

/// The error and its causes on one line, each said once: a typed error
/// that already names its cause (`path: No such file`) is not followed by
/// the cause again.
fn one_line(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let m = cause.to_string();
        if out.contains(&m) {
            continue;
        }
        if !out.is_empty() {
            out += ": ";
        }
        out += &m;
    }
    out
}

fn main() -> ExitCode {
    let args = match cli::Cli::try_parse() {
        Ok(a) => a,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(args.default_log_level()));
    // MASSEST_LOG_FORMAT=json gives one JSON object a line (journald, log shippers)
    // colour only on a terminal, and never with NO_COLOR (journald, files)
    let ansi = std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none();
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_ansi(ansi)
        .with_writer(std::io::stderr);
    if std::env::var("MASSEST_LOG_FORMAT").is_ok_and(|f| f == "json") {
        builder.json().init();
    } else {
        builder.init();
    }
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("massest: {}", one_line(&e));
            ExitCode::from(if e.downcast_ref::<cli::UsageError>().is_some() {
                2
            } else {
                1
            })
        }
    }
}
