//! The daemon as a child process whose standard error is read line by
//! line as it writes it: a test waits for the line that proves what it
//! needs (an event), with a generous bound only as the failure case.

// each test crate uses its own part of it
#![allow(dead_code)]
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

/// How long a test waits for an event before it fails: a bound, never the
/// synchronisation (a loaded machine may start the daemon late).
pub const BOUND: Duration = Duration::from_secs(30);

/// A running `massest` whose standard error is being read.
pub struct DaemonLog {
    child: Child,
    /// Lines as they come; None once standard error closed (the process ended).
    lines: Receiver<Option<String>>,
    seen: String,
    closed: bool,
}

impl DaemonLog {
    /// Starts `massest ARGS` with `envs` set.
    pub fn start(args: &[&str], envs: &[(&str, &str)]) -> Self {
        let mut child = Command::new(env!("CARGO_BIN_EXE_massest"))
            .args(args)
            .envs(envs.iter().copied())
            .env_remove("RUST_LOG")
            .stderr(Stdio::piped())
            .spawn()
            .expect("start massest");
        let stderr = child.stderr.take().expect("piped");
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if tx.send(Some(line)).is_err() {
                    return;
                }
            }
            let _ = tx.send(None);
        });
        Self {
            child,
            lines,
            seen: String::new(),
            closed: false,
        }
    }

    /// The process id.
    pub fn id(&self) -> u32 {
        self.child.id()
    }

    /// Everything written so far.
    pub fn text(&self) -> &str {
        &self.seen
    }

    /// Takes the next line (or the end of standard error) before
    /// `deadline`; false if none came in time.
    fn next(&mut self, deadline: Instant) -> bool {
        let left = deadline.saturating_duration_since(Instant::now());
        match self.lines.recv_timeout(left) {
            Ok(Some(line)) => {
                self.seen += &line;
                self.seen.push('\n');
            }
            Ok(None) | Err(RecvTimeoutError::Disconnected) => self.closed = true,
            Err(RecvTimeoutError::Timeout) => return false,
        }
        true
    }

    /// Waits until what was written so far satisfies `done`; panics naming
    /// `what` (with the text) if the daemon ends first or [`BOUND`] passes.
    pub fn until(&mut self, what: &str, done: impl Fn(&str) -> bool) {
        let deadline = Instant::now() + BOUND;
        while !done(&self.seen) {
            assert!(
                !self.closed,
                "the daemon ended before {what}:\n{}",
                self.seen
            );
            assert!(
                self.next(deadline),
                "no {what} within {BOUND:?}:\n{}",
                self.seen
            );
        }
    }

    /// Waits for the process to end by itself (its standard error closes),
    /// within [`BOUND`]; its exit status.
    pub fn ended(&mut self) -> ExitStatus {
        let deadline = Instant::now() + BOUND;
        while !self.closed {
            if !self.next(deadline) {
                let _ = self.child.kill();
                panic!("the daemon did not end within {BOUND:?}:\n{}", self.seen);
            }
        }
        self.child.wait().expect("wait for massest")
    }

    /// Kills the process (it was only needed until the event); all it wrote.
    pub fn kill(mut self) -> String {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let deadline = Instant::now() + BOUND;
        while !self.closed && self.next(deadline) {}
        self.seen
    }
}

/// Waits until `done()` holds (a file appearing or changing), within
/// [`BOUND`]; panics naming `what`. The short pause between looks only
/// spares the CPU: the condition is the synchronisation.
pub fn until_true(what: &str, mut done: impl FnMut() -> bool) {
    let deadline = Instant::now() + BOUND;
    while !done() {
        assert!(Instant::now() < deadline, "no {what} within {BOUND:?}");
        std::thread::sleep(Duration::from_millis(10));
    }
}
