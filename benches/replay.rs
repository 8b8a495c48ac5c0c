//! Replay throughput on a 55 s, 200 Hz simulated flight (both axes):
//! parse only (tlog reader), read to gated samples, and the full pipeline
//! with estimation. Messages per second = 19565 / time (docs/performance.md).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use massest::mavlink::flight_log::{LogOptions, write_flight};
use massest::mavlink::tlog::TlogReader;
use massest::replay::{read_log, replay};
use massest::sim::{Scenario, simulate};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let mut s = Scenario::paper(0.455, 1);
    s.pitch = true;
    let f = simulate(&s);
    let mut log = Vec::new();
    write_flight(&mut log, &s, &f, &LogOptions::default()).unwrap();
    let mut r = TlogReader::new(&log[..]);
    while r.next_record().unwrap().is_some() {}
    let messages = r.stats().read;
    let mut g = c.benchmark_group("replay");
    g.throughput(Throughput::Elements(messages));
    g.sample_size(20);
    g.bench_function("parse_only", |b| {
        b.iter(|| {
            let mut r = TlogReader::new(black_box(&log[..]));
            while r.next_record().unwrap().is_some() {}
            r.stats().read
        })
    });
    let cfg = massest::settings::replay(&massest::settings::defaults());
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

criterion_group!(all, benches);
criterion_main!(all);
