//! A streaming ULog reader that counts as pyulog counts.
//!
//! The file is a 16-byte header (magic, version, start time) and records
//! of a 3-byte header (u16 size, u8 type) and a payload. Definitions (`F`
//! formats, `I`/`M` info, `P`/`Q` parameters, `B` flag bits) come first;
//! `A` subscribes a topic instance to a msg_id, `D` is a data record of a
//! msg_id, `O` a dropout the logger noticed, `S` a sync marker.
//!
//! As pyulog: a data record counts for its topic when its size is the
//! format's size without trailing padding; the log's last time is the
//! largest data timestamp; a record that would cross an appended-data
//! offset (from the flag bits) is dropped and reading goes on at the
//! offset; a record cut off at the end ends the file. Where the bytes stop
//! making sense (a header with type 0, size 0, or an unknown type over
//! 10000 bytes), the
//! reader moves one byte at a time until a record of a known type that
//! checks out, or the sync marker, starts there: a corrupt stretch,
//! counted. pyulog searches ahead for the sync marker only; on damaged
//! files the two can differ, on intact ones they agree.

use super::layout::{FieldDef, Layout, parse_format};
use crate::logs::window::Window;
use crate::logs::{RecordStats, Resync};
use std::collections::HashMap;
use std::io::{self, Read};
use std::sync::Arc;

/// The first 7 bytes of a ULog file.
pub const MAGIC: [u8; 7] = *b"ULog\x01\x12\x35";
/// The payload of an `S` record.
pub const SYNC: [u8; 8] = [0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12];
/// Header bytes.
const HEADER: usize = 16;
/// Above this size a record of an unknown type is taken as corruption (pyulog's bound).
const MAX_RECORD: usize = 10_000;

/// One subscribed topic instance.
#[derive(Debug, Clone, PartialEq)]
pub struct Subscription {
    /// Topic name.
    pub name: String,
    /// Instance.
    pub multi_id: u8,
    /// The name counts are kept under: `name`, or `name[multi_id]`.
    pub key: String,
    /// Its flattened format.
    pub layout: Arc<Layout>,
}

/// What [`UlogReader::next_item`] hands over.
#[derive(Debug)]
pub enum Item<'a> {
    /// A topic was subscribed to `msg_id` (a data record's key).
    Subscribed {
        /// The id.
        msg_id: u16,
        /// The topic.
        sub: &'a Subscription,
    },
    /// One data record.
    Data {
        /// Its subscription.
        msg_id: u16,
        /// Its topic.
        sub: &'a Subscription,
        /// The payload after the msg_id, `sub.layout.size` bytes.
        payload: &'a [u8],
        /// Its timestamp, us since boot (0 when the format has none).
        t_us: u64,
    },
    /// A parameter (a `P` record: the header's values, or a change in
    /// flight) of a numeric type.
    Parameter {
        /// Its name.
        name: String,
        /// Its value.
        value: f64,
    },
    /// The logger lost data for this long.
    Dropout {
        /// ms.
        ms: u16,
    },
}

/// Kinds of record the reader knows; others are skipped whole.
fn known_type(t: u8) -> bool {
    matches!(
        t,
        b'B' | b'F' | b'I' | b'M' | b'P' | b'Q' | b'A' | b'R' | b'D' | b'L' | b'C' | b'O' | b'S'
    )
}

/// Why a record header is refused (it starts or continues a corrupt
/// stretch): as pyulog, type 0, size 0, or an unknown type over 10000
/// bytes (known types may be larger: a hardfault log in an `M` record).
fn corrupt_header(size: usize, ty: u8) -> bool {
    ty == 0 || size == 0 || (size > MAX_RECORD && !known_type(ty))
}

/// The name and value of a `P` record's payload (key length, `type name`,
/// value), for the numeric types PX4 uses (float, int32_t).
fn parameter(p: &[u8]) -> Option<(String, f64)> {
    let key_len = usize::from(*p.first()?);
    let key = std::str::from_utf8(p.get(1..1 + key_len)?).ok()?;
    let (ty, name) = key.split_once(' ')?;
    let v: [u8; 4] = p.get(1 + key_len..5 + key_len)?.try_into().ok()?;
    let value = match ty {
        "float" => f64::from(f32::from_le_bytes(v)),
        "int32_t" => f64::from(i32::from_le_bytes(v)),
        _ => return None,
    };
    Some((name.to_string(), value))
}

/// A streaming ULog reader.
pub struct UlogReader<R> {
    win: Window<R>,
    /// Start time from the header, us since boot.
    pub start_us: u64,
    /// Largest data timestamp so far (pyulog's last timestamp), us.
    pub last_us: u64,
    formats: HashMap<String, Vec<FieldDef>>,
    /// Flattened formats by name (None: refused), until the next `F` record.
    layouts: HashMap<String, Option<Arc<Layout>>>,
    /// By msg_id, each with the records counted for it.
    subs: Vec<Option<(Subscription, u64)>>,
    /// Counts of msg_ids subscribed again (the old topic keeps its records).
    retired: Vec<(String, u64)>,
    appended: Vec<u64>,
    stats: RecordStats,
    sync: Resync,
}

impl<R: Read> UlogReader<R> {
    /// Reads the header. An error when the stream is not a ULog file.
    pub fn new(inner: R) -> io::Result<Self> {
        let mut win = Window::new(inner);
        win.fill(HEADER)?;
        let h = win.data();
        if h.len() < HEADER || h[..7] != MAGIC {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                "not a ULog file (no ULog header)",
            ));
        }
        let start_us = u64::from_le_bytes(h[8..16].try_into().expect("8 bytes"));
        win.consume(HEADER);
        Ok(Self {
            win,
            start_us,
            last_us: start_us,
            formats: HashMap::new(),
            layouts: HashMap::new(),
            subs: Vec::new(),
            retired: Vec::new(),
            appended: Vec::new(),
            stats: RecordStats::default(),
            sync: Resync::default(),
        })
    }

    /// The counters so far.
    pub fn stats(&self) -> RecordStats {
        let mut st = RecordStats {
            bytes: self.win.bytes,
            ..self.stats.clone()
        };
        let live = self
            .subs
            .iter()
            .flatten()
            .map(|(s, n)| (s.key.as_str(), *n));
        let old = self.retired.iter().map(|(k, n)| (k.as_str(), *n));
        for (key, n) in live.chain(old).filter(|(_, n)| *n > 0) {
            *st.by_type.entry(key.to_string()).or_default() += n;
            st.read += n;
        }
        st
    }

    fn sub(&self, msg_id: u16) -> Option<&Subscription> {
        self.subs.get(usize::from(msg_id))?.as_ref().map(|(s, _)| s)
    }

    /// Subscribes `msg_id` (None: unsubscribes), keeping its old count.
    fn set_sub(&mut self, msg_id: u16, sub: Option<Subscription>) {
        let i = usize::from(msg_id);
        if self.subs.len() <= i {
            self.subs.resize(i + 1, None);
        }
        if let Some((old, n)) = self.subs[i].take() {
            self.retired.push((old.key, n));
        }
        self.subs[i] = sub.map(|s| (s, 0));
    }

    fn skip_corrupt(&mut self, n: usize) {
        self.sync.skip(&mut self.win, &mut self.stats, n);
    }

    /// In a corrupt stretch, whether a record that checks out starts here.
    fn checks_out(&self, size: usize, ty: u8, payload: &[u8]) -> bool {
        match ty {
            b'D' if size >= 2 => {
                let id = u16::from_le_bytes([payload[0], payload[1]]);
                self.sub(id).is_some_and(|s| s.layout.size == size - 2)
            }
            b'D' => false,
            b'S' => size == SYNC.len() && payload == SYNC,
            b'O' => size == 2,
            b'A' => size > 3,
            _ => known_type(ty),
        }
    }

    /// The next subscription, data record or dropout; None at the end.
    pub fn next_item(&mut self) -> io::Result<Option<Item<'_>>> {
        loop {
            self.win.fill(3 + usize::from(u16::MAX))?;
            let avail = self.win.data().len();
            if avail == 0 {
                return Ok(None);
            }
            if avail < 3 {
                self.skip_corrupt(avail);
                continue;
            }
            let d = self.win.data();
            let size = usize::from(u16::from_le_bytes([d[0], d[1]]));
            let ty = d[2];
            // a record crossing the next appended-data offset is dropped
            let end = self.win.offset + 3 + size as u64;
            if let Some(&off) = self.appended.first() {
                if end > off {
                    self.appended.remove(0);
                    let skip = off.saturating_sub(self.win.offset);
                    if skip > 0 && skip <= avail as u64 {
                        self.win.consume(skip as usize);
                    } else if skip > 0 {
                        // the offset lies beyond the buffer: skip up to it
                        let mut left = skip;
                        while left > 0 {
                            self.win.fill(1)?;
                            let n = (self.win.data().len() as u64).min(left);
                            if n == 0 {
                                break;
                            }
                            self.win.consume(n as usize);
                            left -= n;
                        }
                    }
                    continue;
                }
            }
            if corrupt_header(size, ty) {
                self.skip_corrupt(1);
                continue;
            }
            if avail < 3 + size {
                // a record cut off at the end of the file
                self.skip_corrupt(avail);
                continue;
            }
            if self.sync.in_corrupt && !self.checks_out(size, ty, &d[3..3 + size]) {
                self.skip_corrupt(1);
                continue;
            }
            self.sync.in_corrupt = false;
            let payload_at = 3;
            match ty {
                b'F' => {
                    let text = String::from_utf8_lossy(&d[payload_at..payload_at + size]);
                    if let Ok((name, fields)) = parse_format(&text) {
                        self.formats.insert(name, fields);
                        self.layouts.clear();
                    }
                }
                b'B' => {
                    // flag bits: 8 compat, 8 incompat, 3 appended offsets
                    let p = &d[payload_at..payload_at + size];
                    if p.len() >= 40 {
                        self.appended = (0..3)
                            .map(|i| {
                                u64::from_le_bytes(
                                    p[16 + 8 * i..24 + 8 * i].try_into().expect("8 bytes"),
                                )
                            })
                            .filter(|o| *o != 0)
                            .collect();
                        self.appended.sort_unstable();
                    }
                }
                b'A' if size > 3 => {
                    let p = &d[payload_at..payload_at + size];
                    let multi_id = p[0];
                    let msg_id = u16::from_le_bytes([p[1], p[2]]);
                    let name = String::from_utf8_lossy(&p[3..])
                        .trim_end_matches('\0')
                        .to_string();
                    self.win.consume(3 + size);
                    match self.layout(&name) {
                        Some(layout) => {
                            let key = if multi_id > 0 {
                                format!("{name}[{multi_id}]")
                            } else {
                                name.clone()
                            };
                            self.set_sub(
                                msg_id,
                                Some(Subscription {
                                    name,
                                    multi_id,
                                    key,
                                    layout,
                                }),
                            );
                            let sub = self.sub(msg_id).expect("just set");
                            return Ok(Some(Item::Subscribed { msg_id, sub }));
                        }
                        None => {
                            self.set_sub(msg_id, None);
                            continue;
                        }
                    }
                }
                b'D' if size >= 2 => {
                    let msg_id = u16::from_le_bytes([d[3], d[4]]);
                    self.win.consume(3 + size);
                    let Some(sub) = self.sub(msg_id) else {
                        self.stats.unknown_id += 1;
                        continue;
                    };
                    if sub.layout.size != size - 2 {
                        self.stats.undecodable += 1;
                        continue;
                    }
                    let payload = &self.win.prev(size)[2..];
                    let t_us = sub
                        .layout
                        .timestamp
                        .and_then(|t| t.get_u64(payload))
                        .unwrap_or(0);
                    self.last_us = self.last_us.max(t_us);
                    if let Some((_, n)) = &mut self.subs[usize::from(msg_id)] {
                        *n += 1;
                    }
                    let sub = self.sub(msg_id).expect("looked up above");
                    let payload = &self.win.prev(size)[2..];
                    return Ok(Some(Item::Data {
                        msg_id,
                        sub,
                        payload,
                        t_us,
                    }));
                }
                b'P' if size > 1 => {
                    let param = parameter(&d[payload_at..payload_at + size]);
                    self.win.consume(3 + size);
                    if let Some((name, value)) = param {
                        return Ok(Some(Item::Parameter { name, value }));
                    }
                    continue;
                }
                b'O' if size >= 2 => {
                    let ms = u16::from_le_bytes([d[3], d[4]]);
                    self.win.consume(3 + size);
                    self.stats.dropouts += 1;
                    return Ok(Some(Item::Dropout { ms }));
                }
                _ => {}
            }
            self.win.consume(3 + size);
        }
    }

    fn layout(&mut self, name: &str) -> Option<Arc<Layout>> {
        if let Some(l) = self.layouts.get(name) {
            return l.clone();
        }
        let l = Layout::flatten(name, &self.formats).ok().map(Arc::new);
        self.layouts.insert(name.to_string(), l.clone());
        l
    }
}
