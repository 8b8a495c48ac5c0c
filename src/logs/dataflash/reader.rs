//! A streaming DataFlash reader that frames and counts as pymavlink's
//! DFReader does: a record is 0xA3 0x95, a type byte, and the payload its
//! FMT record sized. The first FMT (type 0x80, 89 bytes) is built in; every
//! FMT record defines (or redefines) a type. Bytes that do not start a
//! record of a known type are skipped one at a time (a corrupt stretch,
//! counted); a record cut off at the end ends the file. A FMT record that
//! pymavlink would refuse (an unknown type character) defines nothing and
//! is not counted, and its type's records are skipped like any unknown
//! type's; a FMT whose columns do not fill its stated length defines a
//! type whose records cannot be unpacked, skipped the same way. A FMT
//! never redefines FMT itself.

use super::format::{Format, text};
use super::header::{FMT_LEN, FMT_TYPE, HEAD1, HEAD2};
use crate::logs::window::Window;
use crate::logs::{RecordStats, Resync};
use std::io::{self, Read};
use std::sync::Arc;

/// What [`DataFlashReader::next_item`] hands over.
#[derive(Debug)]
pub enum Item<'a> {
    /// A FMT record defined this type.
    Format(&'a Format),
    /// A record of a defined type.
    Record {
        /// Its format.
        fmt: &'a Format,
        /// The bytes after the 3-byte header.
        payload: &'a [u8],
    },
}

/// A streaming DataFlash reader.
pub struct DataFlashReader<R> {
    win: Window<R>,
    formats: Vec<Option<Arc<Format>>>,
    stats: RecordStats,
    sync: Resync,
}

impl<R: Read> DataFlashReader<R> {
    /// A reader over `inner`.
    pub fn new(inner: R) -> Self {
        let mut formats = vec![None; 256];
        formats[usize::from(FMT_TYPE)] = Format::new(
            FMT_TYPE,
            "FMT",
            FMT_LEN,
            "BBnNZ",
            "Type,Length,Name,Format,Columns",
        )
        .map(Arc::new);
        Self {
            win: Window::new(inner),
            formats,
            stats: RecordStats::default(),
            sync: Resync::default(),
        }
    }

    /// The counters so far.
    pub fn stats(&self) -> RecordStats {
        RecordStats {
            bytes: self.win.bytes,
            ..self.stats.clone()
        }
    }

    fn skip_corrupt(&mut self, n: usize) {
        self.sync.skip(&mut self.win, &mut self.stats, n);
    }

    /// The next FMT definition or record; None at the end.
    pub fn next_item(&mut self) -> io::Result<Option<Item<'_>>> {
        loop {
            self.win.fill(3 + 255)?;
            let d = self.win.data();
            if d.is_empty() {
                return Ok(None);
            }
            if d.len() < 3 {
                let n = d.len();
                self.skip_corrupt(n);
                continue;
            }
            let fmt = match &self.formats[usize::from(d[2])] {
                Some(f) if d[0] == HEAD1 && d[1] == HEAD2 => f.clone(),
                _ => {
                    self.skip_corrupt(1);
                    continue;
                }
            };
            if !fmt.consistent {
                // pymavlink cannot unpack it: scanning goes on after the header
                self.stats.undecodable += 1;
                self.skip_corrupt(3);
                continue;
            }
            if d.len() < fmt.length {
                // a record cut off at the end of the file
                let n = d.len();
                self.skip_corrupt(n);
                continue;
            }
            self.sync.in_corrupt = false;
            if fmt.type_id == FMT_TYPE {
                let p = &d[3..fmt.length];
                let (type_id, length) = (p[0], usize::from(p[1]));
                let (name, chars, labels) = (text(&p[2..6]), text(&p[6..22]), text(&p[22..86]));
                let new = Format::new(type_id, &name, length, &chars, &labels);
                if new.is_none() {
                    // refused as pymavlink refuses it: scanning goes on after the header
                    self.stats.undecodable += 1;
                    self.skip_corrupt(3);
                    continue;
                }
                self.win.consume(fmt.length);
                self.stats.count("FMT");
                // FMT itself is built in: a FMT of FMT (every log's first) redefines nothing
                let id = match new {
                    Some(new) if type_id != FMT_TYPE => {
                        self.formats[usize::from(type_id)] = Some(Arc::new(new));
                        type_id
                    }
                    _ => FMT_TYPE,
                };
                let f = self.formats[usize::from(id)].as_deref().expect("just set");
                return Ok(Some(Item::Format(f)));
            }
            self.win.consume(fmt.length);
            self.stats.count(&fmt.name);
            let f = self.formats[usize::from(fmt.type_id)]
                .as_deref()
                .expect("framed by it");
            let payload = &self.win.prev(fmt.length)[3..];
            return Ok(Some(Item::Record { fmt: f, payload }));
        }
    }
}
