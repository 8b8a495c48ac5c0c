//! The bad-input corpus of the onboard formats: one clean simulated flight
//! (40 s, both axes, 455 g) as a PX4 ULog and as an ArduPilot DataFlash
//! log, and each with one kind of damage: truncation, a corrupt FMT, an
//! unknown id, a ULog dropout, a sample-time jump. `tests/onboard_logs.rs`
//! replays every case; `cargo run --example corpus` writes them as files
//! beside the tlog corpus (docs/robustness.md).

use massest::logs::simulated::{write_dataflash, write_ulog};
use massest::mavlink::flight_log::LogOptions;
use massest::sim::{Scenario, simulate};

/// An onboard log format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Onboard {
    /// PX4 ULog.
    Ulog,
    /// ArduPilot DataFlash.
    DataFlash,
}

impl Onboard {
    /// The file extension the autopilot uses.
    pub fn ext(self) -> &'static str {
        match self {
            Self::Ulog => "ulg",
            Self::DataFlash => "bin",
        }
    }
}

/// One case.
pub struct OnboardCase {
    /// Short name (the file stem).
    pub name: &'static str,
    /// Its format.
    pub format: Onboard,
    /// What was done to the clean log.
    pub damage: &'static str,
    /// The log.
    pub bytes: Vec<u8>,
}

/// The clean flight in `format`.
pub fn clean_log(format: Onboard, seed: u64) -> Vec<u8> {
    let mut s = Scenario::paper(0.455, seed).with_duration(40.0);
    s.pitch = true;
    let f = simulate(&s);
    let mut out = Vec::new();
    match format {
        Onboard::Ulog => write_ulog(&mut out, &s, &f, &LogOptions::default()),
        Onboard::DataFlash => write_dataflash(&mut out, &s, &f, &LogOptions::default()),
    }
    .expect("in memory");
    out
}

/// A ULog file as (header, records of (type, payload)).
pub fn ulog_records(b: &[u8]) -> (Vec<u8>, Vec<(u8, Vec<u8>)>) {
    let mut out = Vec::new();
    let mut at = 16;
    while at + 3 <= b.len() {
        let size = usize::from(u16::from_le_bytes([b[at], b[at + 1]]));
        out.push((b[at + 2], b[at + 3..at + 3 + size].to_vec()));
        at += 3 + size;
    }
    (b[..16].to_vec(), out)
}

/// The bytes of a ULog file.
pub fn ulog_bytes(header: &[u8], recs: &[(u8, Vec<u8>)]) -> Vec<u8> {
    let mut out = header.to_vec();
    for (t, p) in recs {
        out.extend_from_slice(&(p.len() as u16).to_le_bytes());
        out.push(*t);
        out.extend_from_slice(p);
    }
    out
}

/// The msg_id of a subscribed topic.
pub fn ulog_id(recs: &[(u8, Vec<u8>)], topic: &str) -> u16 {
    recs.iter()
        .find(|(t, p)| *t == b'A' && &p[3..] == topic.as_bytes())
        .map(|(_, p)| u16::from_le_bytes([p[1], p[2]]))
        .expect("subscribed")
}

fn is_data_of(r: &(u8, Vec<u8>), id: u16) -> bool {
    r.0 == b'D' && u16::from_le_bytes([r.1[0], r.1[1]]) == id
}

/// A DataFlash log as records of (type, payload), with the lengths its FMTs give.
pub fn df_records(b: &[u8]) -> Vec<(u8, Vec<u8>)> {
    let mut len = vec![0usize; 256];
    len[0x80] = 89;
    let mut out = Vec::new();
    let mut at = 0;
    while at + 3 <= b.len() {
        let t = b[at + 2];
        let n = len[usize::from(t)];
        let p = b[at + 3..at + n].to_vec();
        if t == 0x80 {
            len[usize::from(p[0])] = usize::from(p[1]);
        }
        out.push((t, p));
        at += n;
    }
    out
}

/// The bytes of a DataFlash log.
pub fn df_bytes(recs: &[(u8, Vec<u8>)]) -> Vec<u8> {
    let mut out = Vec::new();
    for (t, p) in recs {
        out.extend_from_slice(&[0xA3, 0x95, *t]);
        out.extend_from_slice(p);
    }
    out
}

/// The type id of a DataFlash message name.
pub fn df_type(recs: &[(u8, Vec<u8>)], name: &str) -> u8 {
    recs.iter()
        .find(|(t, p)| {
            *t == 0x80
                && p[2..6].starts_with(name.as_bytes())
                && (name.len() == 4 || p[2 + name.len()] == 0)
        })
        .map(|(_, p)| p[0])
        .expect("defined")
}

/// Every case, from the clean flights of `seed`.
pub fn onboard_cases(seed: u64) -> Vec<OnboardCase> {
    let u = clean_log(Onboard::Ulog, seed);
    let d = clean_log(Onboard::DataFlash, seed);
    let mut out = Vec::new();
    let mut case = |name, format, damage, bytes| {
        out.push(OnboardCase {
            name,
            format,
            damage,
            bytes,
        })
    };
    case(
        "ulog_clean",
        Onboard::Ulog,
        "none (the reference)",
        u.clone(),
    );
    case(
        "dataflash_clean",
        Onboard::DataFlash,
        "none (the reference)",
        d.clone(),
    );
    case(
        "ulog_truncated",
        Onboard::Ulog,
        "cut at 77 % of the file, mid-record",
        u[..u.len() * 77 / 100].to_vec(),
    );
    case(
        "dataflash_truncated",
        Onboard::DataFlash,
        "cut at 77 % of the file, mid-record",
        d[..d.len() * 77 / 100].to_vec(),
    );

    let (h, recs) = ulog_records(&u);
    let mut bad = recs.clone();
    for (t, p) in bad.iter_mut() {
        if *t == b'F' && p.starts_with(b"sensor_combined:") {
            let text = String::from_utf8_lossy(p).replace("float[3] gyro_rad", "flaot[3] gyro_rad");
            *p = text.into_bytes();
        }
    }
    case(
        "ulog_corrupt_fmt",
        Onboard::Ulog,
        "sensor_combined's format names an unknown type",
        ulog_bytes(&h, &bad),
    );
    let drecs = df_records(&d);
    let imu_type = df_type(&drecs, "IMU");
    let mut bad = drecs.clone();
    for (t, p) in bad.iter_mut() {
        if *t == 0x80 && p[0] == imu_type {
            p[6] = b'w';
        }
    }
    case(
        "dataflash_corrupt_fmt",
        Onboard::DataFlash,
        "the IMU FMT with a type character pymavlink refuses",
        df_bytes(&bad),
    );
    let mut bad = drecs.clone();
    for (t, p) in bad.iter_mut() {
        if *t == 0x80 && p[0] == imu_type {
            p[1] -= 4;
        }
    }
    case(
        "dataflash_fmt_length",
        Onboard::DataFlash,
        "the IMU FMT states 4 bytes fewer than its columns",
        df_bytes(&bad),
    );

    let mut bad = recs.clone();
    let at = bad.len() / 2;
    for k in 0..5 {
        bad.insert(
            at + k * 100,
            (b'D', vec![0xEE, 0x7E, 1, 2, 3, 4, 5, 6, 7, 8]),
        );
    }
    bad.insert(at + 1, (b'X', vec![9; 30]));
    case(
        "ulog_unknown_id",
        Onboard::Ulog,
        "5 data records of an unsubscribed msg_id and one record of an unknown type",
        ulog_bytes(&h, &bad),
    );
    let mut bad = drecs.clone();
    let at = bad.len() / 2;
    for k in 0..5 {
        bad.insert(at + k * 100, (200, vec![1; 12]));
    }
    case(
        "dataflash_unknown_id",
        Onboard::DataFlash,
        "5 records of a type without FMT",
        df_bytes(&bad),
    );

    let imu = ulog_id(&recs, "sensor_combined");
    let data: Vec<usize> = (0..recs.len())
        .filter(|i| is_data_of(&recs[*i], imu))
        .collect();
    let mut bad = recs.clone();
    let (from, to) = (data[4000], data[4040]);
    bad.drain(from..to);
    bad.insert(from, (b'O', 200u16.to_le_bytes().to_vec()));
    case(
        "ulog_dropout",
        Onboard::Ulog,
        "40 IMU records (200 ms) missing in flight, a dropout record instead",
        ulog_bytes(&h, &bad),
    );

    let mut bad = recs.clone();
    let mut n = 0;
    for r in bad.iter_mut() {
        if is_data_of(r, imu) {
            n += 1;
            if n > 4000 {
                let ts = u64::from_le_bytes(r.1[2..10].try_into().expect("8")) + 20_000_000;
                r.1[2..10].copy_from_slice(&ts.to_le_bytes());
            }
        }
    }
    case(
        "ulog_time_jump",
        Onboard::Ulog,
        "sensor_combined timestamps 20 s ahead from mid-flight on",
        ulog_bytes(&h, &bad),
    );
    let mut bad = drecs;
    let mut n = 0;
    for (t, p) in bad.iter_mut() {
        if *t == imu_type {
            n += 1;
            if n > 4000 {
                let ts = u64::from_le_bytes(p[0..8].try_into().expect("8")) - 3_000_000;
                p[0..8].copy_from_slice(&ts.to_le_bytes());
            }
        }
    }
    case(
        "dataflash_time_jump",
        Onboard::DataFlash,
        "IMU TimeUS 3 s back from mid-flight on (a sensor restart)",
        df_bytes(&bad),
    );
    out
}
