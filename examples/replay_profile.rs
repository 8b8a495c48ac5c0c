//! `cargo run --release --example replay_profile -- [RUNS] [WHAT]`: the
//! replay bench's flight (55 s, 200 Hz, both axes, 5 s on the ground each
//! side, written as a tlog: 19565 MAVLink messages) replayed RUNS times
//! (default 200) in one process, so a profiler (`perf record`, callgrind)
//! sees the steady state rather than the set-up. WHAT is `full` (the
//! replay with estimation, the default), `gated` (reader, decoder and
//! gate only) or `parse` (the tlog reader alone). Prints the time a run
//! and the allocations a run (a counting global allocator: the number of
//! `alloc`/`realloc` calls and the bytes asked for), which is why this is
//! an example and not a bench. A test tool, not part of the shipped
//! binary.

use massest::logs::simulated::write_flight;
use massest::logs::tlog::TlogReader;
use massest::mavlink::flight_log::LogOptions;
use massest::replay::{read_log, replay};
use massest::sim::{Scenario, simulate};
use std::alloc::{GlobalAlloc, Layout, System};
use std::hint::black_box;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::time::Instant;

/// The system allocator, counting calls and bytes.
struct Counting;

static CALLS: AtomicU64 = AtomicU64::new(0);
static BYTES: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        CALLS.fetch_add(1, Relaxed);
        BYTES.fetch_add(l.size() as u64, Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        CALLS.fetch_add(1, Relaxed);
        BYTES.fetch_add(n as u64, Relaxed);
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn main() {
    let mut args = std::env::args().skip(1);
    let runs: u32 = args.next().and_then(|a| a.parse().ok()).unwrap_or(200);
    let what = args.next().unwrap_or_else(|| "full".into());
    let mut s = Scenario::paper(0.455, 1);
    s.pitch = true;
    let f = simulate(&s);
    let mut log = Vec::new();
    write_flight(&mut log, &s, &f, &LogOptions::default()).expect("write");
    let cfg = massest::settings::replay(&massest::settings::defaults());
    let (c0, b0) = (CALLS.load(Relaxed), BYTES.load(Relaxed));
    let t0 = Instant::now();
    for _ in 0..runs {
        match what.as_str() {
            "parse" => {
                let mut r = TlogReader::new(black_box(&log[..]));
                while r.next_record().expect("tlog").is_some() {}
                black_box(r.stats().read);
            }
            "gated" => {
                let st = read_log(black_box(&log[..]), &cfg.reader, |s| {
                    black_box(s);
                });
                black_box(st.expect("read"));
            }
            _ => {
                let sum = replay(black_box(&log[..]), "profile", &cfg, None, |_| {});
                black_box(sum.expect("replay"));
            }
        }
    }
    let dt = t0.elapsed().as_secs_f64() / runs as f64;
    let n = runs as f64;
    println!(
        "{what}: {runs} runs, {:.3} ms a run, {:.0} allocations and {:.0} kB asked a run",
        dt * 1e3,
        (CALLS.load(Relaxed) - c0) as f64 / n,
        (BYTES.load(Relaxed) - b0) as f64 / n / 1e3
    );
}
