//! The bad-input corpus: each case a clean simulated flight (both axes,
//! calibrated at its own mass, so it raises no alert) with one kind of
//! damage, as tlog records and as UDP datagrams. Tests replay every case
//! and send it to the daemon; docs/robustness.md says what massest does.

use ::mavlink::{MavHeader, MavlinkVersion};
use massest::mavlink::dialect::{
    HIGHRES_IMU_DATA, MavMessage, PARAM_VALUE_DATA, RAW_IMU_DATA, SCALED_IMU_DATA,
};
use massest::mavlink::flight_log::{LOG_EPOCH_US, LogOptions, flight_messages};
use massest::sim::{Scenario, simulate};

/// One record: log time (us since the epoch) and the frame's bytes.
pub type Record = (u64, Vec<u8>);

/// A damaged flight.
#[derive(Debug, Clone)]
pub struct Case {
    /// Its name.
    pub name: &'static str,
    /// What was done to it.
    pub damage: &'static str,
    /// The records of the tlog.
    pub records: Vec<Record>,
    /// The datagrams of the UDP version (usually one frame each).
    pub datagrams: Vec<Vec<u8>>,
}

fn encode(version: MavlinkVersion, sys: u8, seq: u8, msg: &MavMessage) -> Vec<u8> {
    let mut out = Vec::with_capacity(64);
    let h = MavHeader {
        system_id: sys.into(),
        component_id: 1,
        sequence: seq,
    };
    ::mavlink::write_versioned_msg(&mut out, version, h, msg).expect("a Vec takes any frame");
    out
}

/// The clean flight as (time, system, message), 30 s in flight.
pub fn base_messages(seed: u64) -> (Scenario, Vec<(u64, u8, MavMessage)>) {
    let mut s = Scenario::paper(0.455, seed).with_duration(30.0);
    s.pitch = true;
    let f = simulate(&s);
    let msgs = flight_messages(&s, &f, &LogOptions::default())
        .map(|(t, m)| (LOG_EPOCH_US + t, 1, m))
        .collect();
    (s, msgs)
}

fn frames(msgs: &[(u64, u8, MavMessage)], version: MavlinkVersion) -> Vec<Record> {
    msgs.iter()
        .enumerate()
        .map(|(i, (t, sys, m))| (*t, encode(version, *sys, i as u8, m)))
        .collect()
}

/// In-flight window of record indices (the middle of the flight).
fn middle(n: usize) -> std::ops::Range<usize> {
    n * 45 / 100..n * 55 / 100
}

fn is_imu(m: &MavMessage) -> bool {
    matches!(m, MavMessage::RAW_IMU(_))
}

fn case(name: &'static str, damage: &'static str, records: Vec<Record>) -> Case {
    let datagrams = records.iter().map(|r| r.1.clone()).collect();
    Case {
        name,
        damage,
        records,
        datagrams,
    }
}

/// Every case.
pub fn cases(seed: u64) -> Vec<Case> {
    let (_, base) = base_messages(seed);
    let clean = frames(&base, MavlinkVersion::V2);
    let mid = middle(clean.len());
    let mut out = vec![case("clean", "none (the reference)", clean.clone())];

    // framing damage
    let mut r = clean.clone();
    let k = mid.start;
    let cut = r[k].1.len() / 2;
    r[k].1.truncate(cut);
    let last = r.len() - 1;
    r[last].1.truncate(5);
    out.push(case(
        "cut_record",
        "a record cut mid-frame inside and at the end",
        r,
    ));
    let mut r = clean.clone();
    r.insert(
        k,
        (
            r[k].0,
            vec![
                0xFE, 0x00, 0x13, 0x37, 0xFD, 0xFD, 0x42, 0x00, 0x99, 0x10, 0x20,
            ],
        ),
    );
    out.push(case("garbage", "11 garbage bytes between records", r));
    let mut r = clean.clone();
    for i in mid.clone().step_by(50) {
        let n = r[i].1.len();
        r[i].1[n - 1] ^= 0xA5;
    }
    out.push(case(
        "bad_crc",
        "a bad CRC on every 50th record for 10 % of the flight",
        r,
    ));
    let mut r = clean.clone();
    for i in mid.clone().step_by(50) {
        r[i].1[1] = r[i].1[1].wrapping_add(9);
    }
    out.push(case(
        "bad_length",
        "a wrong length field on every 50th record",
        r,
    ));
    let mut r = clean.clone();
    r.insert(
        k,
        (
            r[k].0,
            vec![
                0xFD, 2, 0, 0, 0, 1, 1, 0xEF, 0xBE, 0x0F, 0x11, 0x22, 0x33, 0x44,
            ],
        ),
    );
    out.push(case("unknown_id", "a frame with an unknown message id", r));
    let v1 = frames(&base, MavlinkVersion::V1);
    let r: Vec<Record> = clean
        .iter()
        .zip(&v1)
        .enumerate()
        .map(|(i, (a, b))| if i % 2 == 0 { a.clone() } else { b.clone() })
        .collect();
    out.push(case("mixed_v1_v2", "MAVLink 1 and 2 frames alternating", r));
    let mut r = clean.clone();
    for i in mid.clone().step_by(40) {
        if r[i].1[0] == 0xFD {
            r[i].1[2] = 0x80;
        }
    }
    out.push(case(
        "unknown_incompat_flags",
        "unknown incompatibility flags on every 40th frame",
        r,
    ));

    // content damage
    let edit = |f: &dyn Fn(usize, &MavMessage) -> Option<MavMessage>| {
        let msgs: Vec<(u64, u8, MavMessage)> = base
            .iter()
            .enumerate()
            .map(|(i, (t, s, m))| {
                (
                    *t,
                    *s,
                    if mid.contains(&i) {
                        f(i, m).unwrap_or_else(|| m.clone())
                    } else {
                        m.clone()
                    },
                )
            })
            .collect();
        frames(&msgs, MavlinkVersion::V2)
    };
    out.push(case(
        "imu_saturation",
        "RAW_IMU at the int16 extremes for 4 s",
        edit(&|_, m| match m {
            MavMessage::RAW_IMU(d) => Some(MavMessage::RAW_IMU(RAW_IMU_DATA {
                xacc: i16::MAX,
                ygyro: i16::MIN,
                ..d.clone()
            })),
            _ => None,
        }),
    ));
    // a PX4-like flight: HIGHRES_IMU in SI units, NaN and Inf in some of them and in ATTITUDE
    let highres: Vec<(u64, u8, MavMessage)> = base
        .iter()
        .enumerate()
        .map(|(i, (t, s, m))| {
            let m = match m {
                MavMessage::RAW_IMU(d) => {
                    let bad = mid.contains(&i) && i % 7 == 0;
                    let g = 9.80665e-3;
                    MavMessage::HIGHRES_IMU(HIGHRES_IMU_DATA {
                        time_usec: d.time_usec,
                        xacc: if bad {
                            f32::NAN
                        } else {
                            (f64::from(d.xacc) * g) as f32
                        },
                        yacc: if bad {
                            f32::INFINITY
                        } else {
                            (f64::from(d.yacc) * g) as f32
                        },
                        zacc: (f64::from(d.zacc) * g) as f32,
                        xgyro: f64::from(d.xgyro) as f32 / 1000.0,
                        ygyro: f64::from(d.ygyro) as f32 / 1000.0,
                        zgyro: f64::from(d.zgyro) as f32 / 1000.0,
                        ..Default::default()
                    })
                }
                MavMessage::ATTITUDE(a) if mid.contains(&i) => {
                    let mut a = a.clone();
                    a.roll = f32::NAN;
                    MavMessage::ATTITUDE(a)
                }
                other => other.clone(),
            };
            (*t, *s, m)
        })
        .collect();
    out.push(case(
        "nan_inf",
        "HIGHRES_IMU (PX4 units) with NaN and Inf in 1 of 7 samples, NaN in ATTITUDE",
        frames(&highres, MavlinkVersion::V2),
    ));
    out.push(case(
        "time_backwards",
        "RAW_IMU time_usec 20 ms in the past on every 10th sample",
        edit(&|i, m| match m {
            MavMessage::RAW_IMU(d) if i % 10 == 0 => Some(MavMessage::RAW_IMU(RAW_IMU_DATA {
                time_usec: d.time_usec - 20_000,
                ..d.clone()
            })),
            _ => None,
        }),
    ));
    let jump = 3 * 3600 * 1_000_000u64;
    let r: Vec<(u64, u8, MavMessage)> = base
        .iter()
        .enumerate()
        .map(|(i, (t, s, m))| match m {
            MavMessage::RAW_IMU(d) if i >= mid.start => (
                *t,
                *s,
                MavMessage::RAW_IMU(RAW_IMU_DATA {
                    time_usec: d.time_usec + jump,
                    ..d.clone()
                }),
            ),
            _ => (*t, *s, m.clone()),
        })
        .collect();
    out.push(case(
        "time_jump",
        "RAW_IMU time_usec jumps 3 hours ahead mid-flight and goes on from there",
        frames(&r, MavlinkVersion::V2),
    ));
    // SCALED_IMU with time_boot_ms wrapping
    let wrap_at = u32::MAX - 10_000;
    let r: Vec<(u64, u8, MavMessage)> = base
        .iter()
        .map(|(t, s, m)| match m {
            MavMessage::RAW_IMU(d) => {
                let ms = ((d.time_usec / 1000) as u32).wrapping_add(wrap_at);
                (
                    *t,
                    *s,
                    MavMessage::SCALED_IMU(SCALED_IMU_DATA {
                        time_boot_ms: ms,
                        xacc: d.xacc,
                        yacc: d.yacc,
                        zacc: d.zacc,
                        xgyro: d.xgyro,
                        ygyro: d.ygyro,
                        zgyro: d.zgyro,
                        ..Default::default()
                    }),
                )
            }
            other => (*t, *s, other.clone()),
        })
        .collect();
    out.push(case(
        "time_boot_ms_wrap",
        "SCALED_IMU whose time_boot_ms wraps past 2^32 in flight",
        frames(&r, MavlinkVersion::V2),
    ));
    let mut r = Vec::new();
    for (i, rec) in clean.iter().enumerate() {
        r.push(rec.clone());
        if mid.contains(&i) {
            r.push(rec.clone());
        }
    }
    out.push(case(
        "duplicates",
        "every frame twice for 10 % of the flight",
        r,
    ));
    let mut r = Vec::new();
    for (i, (t, s, m)) in base.iter().enumerate() {
        r.push((*t, *s, m.clone()));
        if let MavMessage::RAW_IMU(d) = m {
            r.push((
                *t,
                2,
                MavMessage::RAW_IMU(RAW_IMU_DATA {
                    xacc: (i % 300) as i16 * 40,
                    ygyro: -(i as i16 % 200) * 30,
                    ..d.clone()
                }),
            ));
        }
    }
    out.push(case(
        "second_system",
        "a second system (id 2) sends its own RAW_IMU all along",
        frames(&r, MavlinkVersion::V2),
    ));
    let gap = {
        let t0 = base[mid.start].0;
        let r: Vec<(u64, u8, MavMessage)> = base
            .iter()
            .filter(|(t, _, m)| !(is_imu(m) && *t >= t0 && *t < t0 + 5_000_000))
            .cloned()
            .collect();
        frames(&r, MavlinkVersion::V2)
    };
    out.push(case("gap_5s", "no IMU for 5 s in flight", gap));
    let mut r = clean.clone();
    let t = r[k].0;
    let flood: Vec<Record> = (0..60_000u32)
        .map(|i| {
            let m = MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
                param_value: i as f32,
                param_count: 60000,
                param_index: (i % 60000) as u16,
                ..Default::default()
            });
            (
                t + u64::from(i) * 50,
                encode(MavlinkVersion::V2, 1, i as u8, &m),
            )
        })
        .collect();
    r.splice(k..k, flood);
    out.push(case(
        "flood",
        "60 000 extra frames in 3 s (20 000 a second) in flight",
        r,
    ));

    // datagram-only damage: empty, oversized, several frames in one datagram
    let mut c = case(
        "datagrams",
        "empty and 64 KiB datagrams, and 5 frames in one datagram",
        clean.clone(),
    );
    let mut d = Vec::new();
    for (i, rec) in clean.iter().enumerate() {
        if mid.contains(&i) && i % 5 == 0 && i + 5 <= clean.len() {
            d.push(clean[i..i + 5].iter().flat_map(|r| r.1.clone()).collect());
            continue;
        }
        if mid.contains(&i) && i % 5 != 0 {
            continue;
        }
        d.push(rec.1.clone());
        if i == mid.start {
            d.push(Vec::new());
            d.push(vec![0xFD; 65_000]);
        }
    }
    c.datagrams = d;
    out.push(c);
    out
}

/// The tlog bytes of a case.
pub fn tlog(c: &Case) -> Vec<u8> {
    let mut out = Vec::new();
    for (t, b) in &c.records {
        out.extend_from_slice(&t.to_be_bytes());
        out.extend_from_slice(b);
    }
    out
}

/// The datagrams of a case as one file: each a 4-byte big-endian length, then the bytes.
pub fn datagram_file(c: &Case) -> Vec<u8> {
    let mut out = Vec::new();
    for d in &c.datagrams {
        out.extend_from_slice(&(d.len() as u32).to_be_bytes());
        out.extend_from_slice(d);
    }
    out
}
