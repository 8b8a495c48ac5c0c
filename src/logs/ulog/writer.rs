//! Writes ULog files as the PX4 logger does: header, flag bits, info,
//! formats, then subscriptions and data records (trailing padding not
//! written). For simulated flights ([`crate::logs::simulated`]) and tests.
//!
//! The field order of a format is the writer's choice (the ULog spec
//! names fields; it fixes no order): [`FieldOrder::Shuffled`] writes every
//! format's fields in another order than the one given, padding and
//! nested types included, and moves each data record's bytes to match, so
//! that a test can check that a reader finds every field by its name.

use super::layout::{FieldDef, Layout, parse_format};
use super::reader::MAGIC;
use std::collections::HashMap;
use std::io::{self, Write};

/// The order a writer lays a format's fields out in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldOrder {
    /// As given (PX4's order, in the simulated flights).
    AsGiven,
    /// Each format's fields shuffled by a fixed pseudo-random permutation
    /// drawn from the seed (the same seed, the same file).
    Shuffled(u64),
}

/// How one subscription's records are rearranged: for each scalar, its
/// offset and size in the payload given and its offset in the one written.
#[derive(Debug, Clone, Default)]
struct Remap {
    /// The payload size given (the format as given, without trailing padding).
    given: usize,
    /// The payload size written.
    written: usize,
    /// (offset given, bytes, offset written).
    moves: Vec<(usize, usize, usize)>,
}

/// A ULog writer.
pub struct UlogWriter<W: Write> {
    inner: W,
    order: FieldOrder,
    /// The formats as given.
    formats: HashMap<String, Vec<FieldDef>>,
    /// The formats as written.
    written: HashMap<String, Vec<FieldDef>>,
    remaps: HashMap<u16, Remap>,
    next_id: u16,
    rec: Vec<u8>,
}

/// A format definition's text: `name:type field;type[n] field;...`.
fn definition(name: &str, fields: &[FieldDef]) -> String {
    let mut s = format!("{name}:");
    for f in fields {
        if f.array == 0 {
            s.push_str(&format!("{} {};", f.ty, f.name));
        } else {
            s.push_str(&format!("{}[{}] {};", f.ty, f.array, f.name));
        }
    }
    s
}

/// `fields` in a fixed pseudo-random order (Fisher-Yates on a xorshift64
/// stream seeded by `seed` and the format's name).
fn shuffled(name: &str, fields: &[FieldDef], seed: u64) -> Vec<FieldDef> {
    let mut x = name.bytes().fold(seed ^ 0x9E37_79B9_7F4A_7C15, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01B3)
    }) | 1;
    let mut out = fields.to_vec();
    for i in (1..out.len()).rev() {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        out.swap(i, (x % (i as u64 + 1)) as usize);
    }
    out
}

fn invalid(what: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, what)
}

impl<W: Write> UlogWriter<W> {
    /// Writes the header (start time `start_us`, us since boot) and the
    /// flag bits (no appended data); formats in the order given.
    pub fn new(inner: W, start_us: u64) -> io::Result<Self> {
        Self::with_field_order(inner, start_us, FieldOrder::AsGiven)
    }

    /// As [`UlogWriter::new`], the formats' fields laid out in `order`.
    pub fn with_field_order(mut inner: W, start_us: u64, order: FieldOrder) -> io::Result<Self> {
        inner.write_all(&MAGIC)?;
        inner.write_all(&[1])?;
        inner.write_all(&start_us.to_le_bytes())?;
        let mut w = Self {
            inner,
            order,
            formats: HashMap::new(),
            written: HashMap::new(),
            remaps: HashMap::new(),
            next_id: 0,
            rec: Vec::with_capacity(256),
        };
        w.record(b'B', &[0u8; 40])?;
        Ok(w)
    }

    fn record(&mut self, ty: u8, payload: &[u8]) -> io::Result<()> {
        let size = u16::try_from(payload.len())
            .map_err(|_| invalid(format!("ULog record of {} bytes", payload.len())))?;
        self.rec.clear();
        self.rec.extend_from_slice(&size.to_le_bytes());
        self.rec.push(ty);
        self.rec.extend_from_slice(payload);
        self.inner.write_all(&self.rec)
    }

    /// An info record: `key` is typed (`char[N] sys_name`), `value` its bytes.
    pub fn info(&mut self, key: &str, value: &[u8]) -> io::Result<()> {
        self.keyed(b'I', key, value)
    }

    /// A parameter record: `key` is typed (`float THR_MDL_FAC`, `int32_t
    /// PWM_MAIN_MIN`), `value` its bytes.
    pub fn parameter(&mut self, key: &str, value: &[u8]) -> io::Result<()> {
        self.keyed(b'P', key, value)
    }

    /// A record of a typed key and its value's bytes (info, parameter).
    fn keyed(&mut self, ty: u8, key: &str, value: &[u8]) -> io::Result<()> {
        let len = u8::try_from(key.len()).map_err(|_| invalid(format!("key {key}")))?;
        let mut p = vec![len];
        p.extend_from_slice(key.as_bytes());
        p.extend_from_slice(value);
        self.record(ty, &p)
    }

    /// A format definition (`name:type field;...`), written in the
    /// writer's field order.
    pub fn format(&mut self, def: &str) -> io::Result<()> {
        let (name, fields) = parse_format(def).map_err(|e| invalid(format!("{def}: {e}")))?;
        let text = match self.order {
            FieldOrder::AsGiven => def.to_string(),
            FieldOrder::Shuffled(seed) => definition(&name, &shuffled(&name, &fields, seed)),
        };
        let (_, written) = parse_format(&text).map_err(|e| invalid(format!("{text}: {e}")))?;
        self.written.insert(name.clone(), written);
        self.formats.insert(name, fields);
        self.record(b'F', text.as_bytes())
    }

    /// Subscribes `name` instance `multi_id`; returns its msg_id.
    pub fn subscribe(&mut self, name: &str, multi_id: u8) -> io::Result<u16> {
        let flat =
            |formats| Layout::flatten(name, formats).map_err(|e| invalid(format!("{name}: {e}")));
        let (given, written) = (flat(&self.formats)?, flat(&self.written)?);
        // the fields of the payload given, each to its place in the one written
        let moves = given
            .fields()
            .filter_map(|(n, g)| {
                let w = written.field(n)?;
                Some((g.offset, g.ty.size(), w.offset))
            })
            .filter(|(o, n, _)| o + n <= given.size)
            .collect();
        let id = self.next_id;
        self.next_id += 1;
        self.remaps.insert(
            id,
            Remap {
                given: given.size,
                written: written.size,
                moves,
            },
        );
        let mut p = vec![multi_id];
        p.extend_from_slice(&id.to_le_bytes());
        p.extend_from_slice(name.as_bytes());
        self.record(b'A', &p)?;
        Ok(id)
    }

    /// One data record of `msg_id`: `payload` is the topic's fields in the
    /// order given to [`UlogWriter::format`], as many bytes as that format
    /// without trailing padding; written in the writer's field order
    /// (padding that is no longer trailing as zeros).
    pub fn data(&mut self, msg_id: u16, payload: &[u8]) -> io::Result<()> {
        let Some(r) = self.remaps.get(&msg_id) else {
            return Err(invalid(format!("msg_id {msg_id} is not subscribed")));
        };
        if r.given != payload.len() {
            return Err(invalid(format!(
                "msg_id {msg_id}: {} bytes, its format has {}",
                payload.len(),
                r.given
            )));
        }
        let mut p = Vec::with_capacity(2 + r.written);
        p.extend_from_slice(&msg_id.to_le_bytes());
        match self.order {
            FieldOrder::AsGiven => p.extend_from_slice(payload),
            FieldOrder::Shuffled(_) => {
                p.resize(2 + r.written, 0);
                for &(from, n, to) in &r.moves {
                    p[2 + to..2 + to + n].copy_from_slice(&payload[from..from + n]);
                }
            }
        }
        self.record(b'D', &p)
    }

    /// A dropout of `ms` milliseconds.
    pub fn dropout(&mut self, ms: u16) -> io::Result<()> {
        self.record(b'O', &ms.to_le_bytes())
    }

    /// A sync record.
    pub fn sync(&mut self) -> io::Result<()> {
        self.record(b'S', &super::reader::SYNC)
    }

    /// Flushes and returns the inner writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.inner.flush()?;
        Ok(self.inner)
    }
}

/// Little-endian fields in order: a data record's payload.
#[derive(Debug, Clone, Default)]
pub struct Fields(pub Vec<u8>);

impl Fields {
    /// An empty payload.
    pub fn new() -> Self {
        Self(Vec::with_capacity(96))
    }
    /// Appends a u64.
    pub fn u64(mut self, v: u64) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    /// Appends an i32.
    pub fn i32(mut self, v: i32) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    /// Appends a u32.
    pub fn u32(mut self, v: u32) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    /// Appends a u16.
    pub fn u16(mut self, v: u16) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    /// Appends a u8 (or bool).
    pub fn u8(mut self, v: u8) -> Self {
        self.0.push(v);
        self
    }
    /// Appends an f32.
    pub fn f32(mut self, v: f32) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    /// Appends `n` zero bytes.
    pub fn zeros(mut self, n: usize) -> Self {
        self.0.resize(self.0.len() + n, 0);
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::logs::ulog::reader::{Item, UlogReader};
    use std::collections::BTreeMap;

    const FORMATS: [&str; 2] = [
        "wheel:uint8_t id;uint8_t[3] _padding0;float speed;",
        "rover:uint64_t timestamp;wheel[2] wheels;int16_t[3] trim;bool ok;uint8_t[5] _padding0;",
    ];

    /// Every field of every record read back, by its flattened name.
    fn read_back(order: FieldOrder) -> (Vec<u8>, Vec<BTreeMap<String, f64>>) {
        let mut w = UlogWriter::with_field_order(Vec::new(), 1000, order).unwrap();
        for f in FORMATS {
            w.format(f).unwrap();
        }
        let id = w.subscribe("rover", 0).unwrap();
        for k in 0..3u8 {
            let p = Fields::new()
                .u64(2000 + u64::from(k))
                .u8(1)
                .zeros(3)
                .f32(1.5 * f32::from(k))
                .u8(2)
                .zeros(3)
                .f32(-2.5)
                .u16(7)
                .u16(65535)
                .u16(u16::from(k))
                .u8(1);
            w.data(id, &p.0).unwrap();
        }
        let bytes = w.finish().unwrap();
        let mut r = UlogReader::new(&bytes[..]).unwrap();
        let mut rows = Vec::new();
        while let Some(item) = r.next_item().unwrap() {
            if let Item::Data { sub, payload, .. } = item {
                rows.push(
                    sub.layout
                        .fields()
                        .filter(|(n, _)| !n.contains("_padding"))
                        .map(|(n, f)| (n.to_string(), f.get(payload).unwrap()))
                        .collect(),
                );
            }
        }
        assert_eq!(r.stats().undecodable, 0);
        (bytes, rows)
    }

    #[test]
    fn nested_types_arrays_and_padding_read_the_same_in_any_field_order() {
        let (given, rows) = read_back(FieldOrder::AsGiven);
        assert_eq!(rows.len(), 3);
        assert_eq!(rows[2]["wheels[0].speed"], 3.0);
        assert_eq!(rows[2]["wheels[1].id"], 2.0);
        assert_eq!(rows[1]["trim[1]"], -1.0);
        for seed in 0..8 {
            let (bytes, shuffled) = read_back(FieldOrder::Shuffled(seed));
            assert_ne!(bytes, given, "seed {seed}");
            assert_eq!(shuffled, rows, "seed {seed}");
        }
    }
}
