//! A simulated flight's vertical (thrust) channel written as a tlog, a
//! ULog and a DataFlash log reads back as the same vertical samples: the
//! specific force within RAW_IMU's milli-g, the motor outputs within 1 us
//! of PWM, the voltage within 1 mV and the current within 10 mA, each
//! held from its latest message (motors at 50 Hz, battery at 10 Hz) at the
//! IMU's 200 Hz, and the three formats agreeing sample for sample.

use massest::ingest::{LogStats, read_log};
use massest::logs::simulated::{write_dataflash, write_flight, write_ulog};
use massest::mavlink::flight_log::LogOptions;
use massest::sample::{Input, MAX_MOTORS, ThrustSource, VerticalSample, VerticalSeries};
use massest::settings;
use massest::sim::{Flight, Scenario, simulate};
use massest::thrust_curve::ThrustCurve;
use massest::thrust_inputs::OutputUnit;

/// A vertical series of `n` samples at period `ts`: a quad whose collective
/// and motor spread move, the specific force following, the battery
/// sagging from 16.4 V with a current of 8 to 12 A.
fn series(n: usize, ts: f64) -> VerticalSeries {
    let mut v = VerticalSeries {
        motor_count: 4,
        ..Default::default()
    };
    for k in 0..n {
        let t = k as f64 * ts;
        let c = 0.5 + 0.08 * (0.7 * t).sin();
        let mut m = [0.0f32; MAX_MOTORS];
        for (i, x) in m.iter_mut().take(4).enumerate() {
            *x = (c + 0.02 * (1.3 * t + i as f64).sin()) as f32;
        }
        v.motors.push(m);
        v.specific_force
            .push(9.81 * (1.0 + 0.15 * (c - 0.5)) + 0.05 * (9.0 * t).sin());
        v.voltage_v.push((16.4 - 0.01 * t) as f32);
        v.current_a.push((10.0 + 2.0 * (0.7 * t).sin()) as f32);
        v.climb_m_s.push((1.5 * (0.3 * t).sin()) as f32);
    }
    v
}

fn flight() -> (Scenario, Flight) {
    let s = Scenario::paper(0.455, 3).with_duration(20.0);
    let mut f = simulate(&s);
    f.vertical = Some(series(f.roll.len(), s.ts));
    (s, f)
}

/// The flight samples' vertical samples by IMU sample index since take-off.
fn read_back(bytes: &[u8], takeoff_s: f64, ts: f64) -> (Vec<(usize, VerticalSample)>, LogStats) {
    let cfg = settings::reader(&settings::defaults());
    let mut out = Vec::new();
    let st = read_log(bytes, &cfg, |i| {
        if let Input::Sample(s) = i {
            let k = ((s.t_s - takeoff_s) / ts).round() as usize;
            out.push((
                k,
                s.vertical
                    .expect("every flight sample has a vertical sample"),
            ));
        }
    })
    .unwrap();
    (out, st)
}

/// The sample of `truth` a reader holds at IMU sample `k`: the latest
/// message of each kind, sent every `motor_every` and `battery_every`
/// samples (the ground time before take-off is a multiple of both).
fn held(truth: &VerticalSeries, k: usize) -> VerticalSample {
    let (m, b) = (k - k % 4, k - k % 20);
    VerticalSample {
        motors: truth.motors[m],
        voltage_v: Some(truth.voltage_v[b]),
        current_a: Some(truth.current_a[b]),
        climb_m_s: Some(truth.climb_m_s[b]),
        ..truth.sample(k)
    }
}

/// The curve as its parameters (f32) state it.
fn as_logged(c: &ThrustCurve) -> ThrustCurve {
    let f = |x: f64| f64::from(x as f32);
    ThrustCurve {
        expo: f(c.expo),
        spin_min: f(c.spin_min),
        spin_max: f(c.spin_max),
        voltage_ref_v: f(c.voltage_ref_v),
        ..*c
    }
}

/// GIVEN one simulated flight with a vertical channel WHEN written in all
/// three formats and read back THEN every flight sample carries the
/// vertical sample the messages held (within the formats' quantisation),
/// and the three formats give the same samples.
#[test]
fn the_vertical_channel_reads_back_alike_from_every_format() {
    let (s, f) = flight();
    let truth = f.vertical.clone().unwrap();
    let opts = LogOptions::default();
    let mut logs: Vec<(&str, Vec<u8>, f64)> = Vec::new();
    let mut b = Vec::new();
    let t = write_flight(&mut b, &s, &f, &opts).unwrap();
    logs.push(("tlog", b, t));
    let mut b = Vec::new();
    let t = write_ulog(&mut b, &s, &f, &opts).unwrap();
    logs.push(("ulog", b, t));
    let mut b = Vec::new();
    let t = write_dataflash(&mut b, &s, &f, &opts).unwrap();
    logs.push(("dataflash", b, t));
    let mut read = Vec::new();
    for (name, bytes, takeoff) in &logs {
        let (samples, st) = read_back(bytes, *takeoff, s.ts);
        assert!(samples.len() > 3000, "{name}: {} samples", samples.len());
        assert_eq!(st.vertical.counters.samples, st.samples.used, "{name}");
        assert_eq!(st.vertical.motor_count, Some(4), "{name}");
        assert_eq!(st.vertical.motors, Some(OutputUnit::Pwm), "{name}");
        assert_eq!(st.vertical.curve, as_logged(&opts.curve), "{name}");
        for (k, v) in &samples {
            let want = held(&truth, *k);
            assert_eq!(v.source, ThrustSource::Motors, "{name} {k}");
            assert_eq!(v.motor_count, 4);
            assert!(
                (v.specific_force - want.specific_force).abs() < 0.006,
                "{name} {k}: f_z {} against {}",
                v.specific_force,
                want.specific_force
            );
            for (a, b) in v.outputs().iter().zip(want.outputs()) {
                assert!((a - b).abs() < 6e-4, "{name} {k}: motor {a} against {b}");
            }
            let dv = v.voltage_v.unwrap() - want.voltage_v.unwrap();
            let da = v.current_a.unwrap() - want.current_a.unwrap();
            assert!(
                dv.abs() < 1e-3 && da.abs() < 1e-2,
                "{name} {k}: battery {dv} {da}"
            );
            // DataFlash's CRt is an int16 of cm/s
            let dw = v.climb_m_s.unwrap() - want.climb_m_s.unwrap();
            assert!(dw.abs() < 0.0051, "{name} {k}: climb rate {dw}");
        }
        read.push(samples);
    }
    for other in &read[1..] {
        assert_eq!(other.len(), read[0].len());
        for ((k, a), (j, b)) in read[0].iter().zip(other) {
            assert_eq!(k, j);
            assert!((a.specific_force - b.specific_force).abs() < 1e-5);
            assert_eq!(a.outputs(), b.outputs());
        }
    }
}

/// GIVEN a flight without a vertical channel WHEN written and read back
/// THEN no flight sample carries a vertical sample.
#[test]
fn a_flight_without_a_vertical_channel_gives_none() {
    let s = Scenario::paper(0.455, 3).with_duration(10.0);
    let f = simulate(&s);
    let mut b = Vec::new();
    write_flight(&mut b, &s, &f, &LogOptions::default()).unwrap();
    let cfg = settings::reader(&settings::defaults());
    let mut n = 0;
    let st = read_log(&b[..], &cfg, |i| {
        if let Input::Sample(s) = i {
            assert_eq!(s.vertical, None);
            n += 1;
        }
    })
    .unwrap();
    assert!(n > 1000);
    assert_eq!(st.vertical.counters.none, st.samples.used);
}

/// GIVEN a vehicle whose autopilot (component 1) and a companion computer
/// (component 191) both send SYS_STATUS WHEN ingested THEN only the
/// autopilot's is the battery.
#[test]
fn only_the_autopilots_battery_is_read() {
    use massest::ingest::Ingest;
    use massest::mavlink::dialect::{MavMessage, SYS_STATUS_DATA};
    use massest::mavlink::flight_log::heartbeat;
    let mut ingest = Ingest::new(settings::reader(&settings::defaults()));
    let sys = |mv| {
        MavMessage::SYS_STATUS(SYS_STATUS_DATA {
            voltage_battery: mv,
            current_battery: -1,
            ..Default::default()
        })
    };
    ingest.push(0.0, 1, 1, &heartbeat(true));
    ingest.push(0.1, 1, 191, &sys(5000));
    assert_eq!(ingest.vertical.counters.battery_records, 0);
    ingest.push(0.2, 1, 1, &sys(16_000));
    assert_eq!(ingest.vertical.counters.battery_records, 1);
}

/// GIVEN a vertical channel without a battery reading WHEN written in all
/// three formats and read back THEN the samples carry no voltage (no
/// battery message is written, so none is made up).
#[test]
fn a_vertical_channel_without_a_battery_gives_no_voltage() {
    let (s, mut f) = flight();
    if let Some(v) = &mut f.vertical {
        v.voltage_v.clear();
        v.current_a.clear();
    }
    let opts = LogOptions::default();
    type Writer = fn(&mut Vec<u8>, &Scenario, &Flight, &LogOptions) -> std::io::Result<f64>;
    let writers: [(&str, Writer); 3] = [
        ("tlog", |w, s, f, o| write_flight(w, s, f, o)),
        ("ulog", |w, s, f, o| write_ulog(w, s, f, o)),
        ("dataflash", |w, s, f, o| write_dataflash(w, s, f, o)),
    ];
    for (name, write) in writers {
        let mut b = Vec::new();
        let takeoff = write(&mut b, &s, &f, &opts).unwrap();
        let (samples, st) = read_back(&b, takeoff, s.ts);
        assert!(samples.len() > 3000, "{name}");
        assert!(
            samples
                .iter()
                .all(|(_, v)| v.voltage_v.is_none() && v.current_a.is_none()),
            "{name}"
        );
        assert_eq!(st.vertical.battery, None, "{name}");
        assert_eq!(st.vertical.counters.bad_battery, 0, "{name}");
    }
}
