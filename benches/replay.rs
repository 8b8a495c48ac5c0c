//! Replay throughput per IMU sample of one 55 s, 200 Hz simulated flight
//! (both axes, 5 s on the ground each side: 13000 IMU samples) written as a
//! tlog, a PX4 ULog and an ArduPilot DataFlash log: parse only (the
//! format's reader), read to gated samples (reader, decoder, gate), and the
//! full pipeline with estimation. Elements are IMU samples, so the formats
//! compare per sample (docs/flight-logs.md); each group prints its
//! records a run, the conversion to records (messages) a second.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use massest::logs::dataflash::DataFlashReader;
use massest::logs::simulated::write_flight;
use massest::logs::simulated::{write_dataflash, write_ulog};
use massest::logs::tlog::TlogReader;
use massest::logs::ulog::UlogReader;
use massest::mavlink::flight_log::LogOptions;
use massest::replay::{read_log, replay};
use massest::sim::{Scenario, simulate};
use std::hint::black_box;

fn parse(name: &str, log: &[u8]) -> u64 {
    match name {
        "tlog" => {
            let mut r = TlogReader::new(log);
            while r.next_record().unwrap().is_some() {}
            r.stats().read
        }
        "ulog" => {
            let mut r = UlogReader::new(log).unwrap();
            while r.next_item().unwrap().is_some() {}
            r.stats().read
        }
        _ => {
            let mut r = DataFlashReader::new(log);
            while r.next_item().unwrap().is_some() {}
            r.stats().read
        }
    }
}

fn benches(c: &mut Criterion) {
    let mut s = Scenario::paper(0.455, 1);
    s.pitch = true;
    let f = simulate(&s);
    let o = LogOptions::default();
    let mut logs = vec![
        ("tlog", Vec::new()),
        ("ulog", Vec::new()),
        ("dataflash", Vec::new()),
    ];
    write_flight(&mut logs[0].1, &s, &f, &o).unwrap();
    write_ulog(&mut logs[1].1, &s, &f, &o).unwrap();
    write_dataflash(&mut logs[2].1, &s, &f, &o).unwrap();
    let samples = ((f.roll.len() as f64 * s.ts + 2.0 * o.ground_s) / s.ts).round() as u64;
    let cfg = massest::settings::replay(&massest::settings::defaults());
    for (name, log) in &logs {
        // the conversion to records (MAVLink messages for the tlog) a second
        eprintln!(
            "replay_{name}: {} records, {samples} IMU samples a run",
            parse(name, log)
        );
        let mut g = c.benchmark_group(format!("replay_{name}"));
        g.throughput(Throughput::Elements(samples));
        g.sample_size(20);
        g.bench_function("parse_only", |b| b.iter(|| parse(name, black_box(log))));
        g.bench_function("gated_samples", |b| {
            b.iter(|| {
                read_log(black_box(&log[..]), &cfg.reader, |s| {
                    black_box(s);
                })
            })
        });
        g.bench_function("with_estimation", |b| {
            b.iter(|| replay(black_box(&log[..]), "bench", &cfg, None, |_| {}))
        });
        g.finish();
    }
}

criterion_group!(all, benches);
criterion_main!(all);
