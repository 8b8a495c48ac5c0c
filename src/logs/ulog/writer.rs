//! Writes ULog files as the PX4 logger does: header, flag bits, info,
//! formats, then subscriptions and data records (trailing padding not
//! written). For simulated flights ([`crate::logs::simulated`]) and tests.

use super::layout::{Layout, parse_format};
use super::reader::MAGIC;
use std::collections::HashMap;
use std::io::{self, Write};

/// A ULog writer.
pub struct UlogWriter<W: Write> {
    inner: W,
    formats: HashMap<String, Vec<super::layout::FieldDef>>,
    sizes: HashMap<u16, usize>,
    next_id: u16,
    rec: Vec<u8>,
}

fn invalid(what: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, what)
}

impl<W: Write> UlogWriter<W> {
    /// Writes the header (start time `start_us`, us since boot) and the
    /// flag bits (no appended data).
    pub fn new(mut inner: W, start_us: u64) -> io::Result<Self> {
        inner.write_all(&MAGIC)?;
        inner.write_all(&[1])?;
        inner.write_all(&start_us.to_le_bytes())?;
        let mut w = Self {
            inner,
            formats: HashMap::new(),
            sizes: HashMap::new(),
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
        let len = u8::try_from(key.len()).map_err(|_| invalid(format!("info key {key}")))?;
        let mut p = vec![len];
        p.extend_from_slice(key.as_bytes());
        p.extend_from_slice(value);
        self.record(b'I', &p)
    }

    /// A format definition (`name:type field;...`).
    pub fn format(&mut self, def: &str) -> io::Result<()> {
        let (name, fields) = parse_format(def).map_err(|e| invalid(format!("{def}: {e}")))?;
        self.formats.insert(name, fields);
        self.record(b'F', def.as_bytes())
    }

    /// Subscribes `name` instance `multi_id`; returns its msg_id.
    pub fn subscribe(&mut self, name: &str, multi_id: u8) -> io::Result<u16> {
        let layout =
            Layout::flatten(name, &self.formats).map_err(|e| invalid(format!("{name}: {e}")))?;
        let id = self.next_id;
        self.next_id += 1;
        self.sizes.insert(id, layout.size);
        let mut p = vec![multi_id];
        p.extend_from_slice(&id.to_le_bytes());
        p.extend_from_slice(name.as_bytes());
        self.record(b'A', &p)?;
        Ok(id)
    }

    /// One data record of `msg_id`: `payload` is the topic's fields in order,
    /// as many bytes as its format without trailing padding.
    pub fn data(&mut self, msg_id: u16, payload: &[u8]) -> io::Result<()> {
        match self.sizes.get(&msg_id) {
            Some(&n) if n == payload.len() => {}
            Some(&n) => {
                return Err(invalid(format!(
                    "msg_id {msg_id}: {} bytes, its format has {n}",
                    payload.len()
                )));
            }
            None => return Err(invalid(format!("msg_id {msg_id} is not subscribed"))),
        }
        let mut p = Vec::with_capacity(2 + payload.len());
        p.extend_from_slice(&msg_id.to_le_bytes());
        p.extend_from_slice(payload);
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
