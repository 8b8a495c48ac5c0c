//! Writes DataFlash logs as ArduPilot's logger does: the FMT of FMT first,
//! a FMT record before a type's first record, then records of
//! 0xA3 0x95, the type, and the columns packed little-endian.

use super::format::{Format, column};
use super::header::{FMT_LEN, FMT_TYPE, HEAD1, HEAD2};
use std::io::{self, Write};

/// A DataFlash writer.
pub struct DataFlashWriter<W: Write> {
    inner: W,
    lengths: Vec<Option<usize>>,
    rec: Vec<u8>,
}

fn invalid(what: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, what)
}

fn padded(s: &str, n: usize) -> Vec<u8> {
    let mut b = s.as_bytes().to_vec();
    b.resize(n, 0);
    b
}

impl<W: Write> DataFlashWriter<W> {
    /// A writer; writes the FMT of FMT.
    pub fn new(inner: W) -> io::Result<Self> {
        let mut w = Self {
            inner,
            lengths: vec![None; 256],
            rec: Vec::with_capacity(256),
        };
        w.define(FMT_TYPE, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns")?;
        Ok(w)
    }

    /// Writes the FMT record of a type: its name (up to 4 characters), its
    /// format characters and comma-separated column labels.
    pub fn define(&mut self, type_id: u8, name: &str, chars: &str, labels: &str) -> io::Result<()> {
        let mut len = 3;
        for c in chars.bytes() {
            len += column(c)
                .ok_or_else(|| invalid(format!("{name}: format character {}", c as char)))?
                .size;
        }
        if name.len() > 4 || chars.len() > 16 || labels.len() > 64 || len > 255 {
            return Err(invalid(format!("{name}: does not fit a FMT record")));
        }
        let fmt = Format::new(type_id, name, len, chars, labels)
            .ok_or_else(|| invalid(format!("{name}: bad format {chars}")))?;
        debug_assert!(fmt.consistent);
        self.lengths[usize::from(type_id)] = Some(len);
        let mut p = vec![type_id, len as u8];
        p.extend(padded(name, 4));
        p.extend(padded(chars, 16));
        p.extend(padded(labels, 64));
        debug_assert_eq!(p.len() + 3, FMT_LEN);
        self.raw(FMT_TYPE, &p)
    }

    fn raw(&mut self, type_id: u8, payload: &[u8]) -> io::Result<()> {
        self.rec.clear();
        self.rec.extend_from_slice(&[HEAD1, HEAD2, type_id]);
        self.rec.extend_from_slice(payload);
        self.inner.write_all(&self.rec)
    }

    /// One record of a defined type: `payload` its columns packed.
    pub fn write(&mut self, type_id: u8, payload: &[u8]) -> io::Result<()> {
        match self.lengths[usize::from(type_id)] {
            Some(len) if len == payload.len() + 3 => self.raw(type_id, payload),
            Some(len) => Err(invalid(format!(
                "type {type_id}: {} payload bytes, its FMT has {}",
                payload.len(),
                len - 3
            ))),
            None => Err(invalid(format!("type {type_id} has no FMT"))),
        }
    }

    /// Flushes and returns the inner writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.inner.flush()?;
        Ok(self.inner)
    }
}
