//! Telemetry logs (`.tlog`, as MAVProxy, QGroundControl, Mission Planner
//! and pymavlink write them): records of an 8-byte big-endian timestamp
//! (microseconds since the Unix epoch; MAVProxy keeps a link number in the
//! low two bits) followed by one raw MAVLink v1 or v2 frame.
//!
//! The reader streams (constant memory), is generic over `Read`, keeps
//! every timestamp, and never panics on damage: a frame that does not
//! check out where a record should start begins a corrupt stretch, skipped
//! byte by byte until a timestamp and a checked frame line up again; a
//! record cut off at the end is a corrupt stretch too. A frame with a
//! message id the dialect does not know is skipped whole when a valid
//! record follows it. Counting follows pymavlink: a frame is read when its
//! CRC checks (with a known message id), whether or not the typed payload
//! decodes.

use crate::logs::Resync;
use crate::logs::id_counts::IdCounts;
use crate::logs::window::Window;
use crate::mavlink::dialect::MavMessage;
use crate::mavlink::frame::{Catalogue, Invalid, Parse, parse};
use ::mavlink::{MavHeader, MavlinkVersion};
use std::io::{self, Read, Write};

/// Bytes of the longest record: timestamp and a signed v2 frame.
const MAX_RECORD: usize = 8 + 10 + 255 + 2 + 13;
/// A resynchronised record must be within this of the last good timestamp.
const RESYNC_WINDOW_US: u64 = 7 * 24 * 3600 * 1_000_000;

/// One record.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Log timestamp, microseconds since the Unix epoch.
    pub t_us: u64,
    /// Frame version.
    pub version: MavlinkVersion,
    /// Sender system id.
    pub system_id: u8,
    /// Sender component id.
    pub component_id: u8,
    /// Sequence number.
    pub seq: u8,
    /// Message id.
    pub message_id: u32,
    /// Message name.
    pub name: &'static str,
    /// The typed message (None when the payload did not decode).
    pub message: Option<MavMessage>,
    /// The frame carried a signature.
    pub signed: bool,
}

impl Record {
    /// A record of nothing, to be overwritten (the reader's slot).
    fn empty() -> Self {
        Self {
            t_us: 0,
            version: MavlinkVersion::V2,
            system_id: 0,
            component_id: 0,
            seq: 0,
            message_id: 0,
            name: "",
            message: None,
            signed: false,
        }
    }
}

/// What the reader saw (the counters every log reader keeps).
pub use crate::logs::RecordStats as TlogStats;

/// A streaming tlog reader.
pub struct TlogReader<R> {
    win: Window<R>,
    cat: Catalogue,
    stats: TlogStats,
    counts: IdCounts,
    /// The record last read.
    rec: Option<Record>,
    last_t_us: Option<u64>,
    sync: Resync,
}

impl<R: Read> TlogReader<R> {
    /// A reader over `inner`.
    pub fn new(inner: R) -> Self {
        Self {
            win: Window::new(inner),
            cat: Catalogue::default(),
            stats: TlogStats::default(),
            counts: IdCounts::default(),
            rec: None,
            last_t_us: None,
            sync: Resync::default(),
        }
    }

    /// The counters so far.
    pub fn stats(&self) -> TlogStats {
        let mut stats = TlogStats {
            bytes: self.win.bytes,
            ..self.stats.clone()
        };
        self.counts.add_to(&mut stats);
        stats
    }

    fn skip_corrupt(&mut self, n: usize) {
        self.sync.skip(&mut self.win, &mut self.stats, n);
    }

    fn plausible(&self, t_us: u64) -> bool {
        self.last_t_us
            .is_none_or(|last| t_us.abs_diff(last) <= RESYNC_WINDOW_US)
    }

    /// Whether a checked record starts at `at` (relative to `start`), or the data ends there.
    fn record_or_end_at(&mut self, at: usize) -> bool {
        let avail = self.win.data();
        if at == avail.len() && self.win.at_eof() {
            return true;
        }
        if avail.len() < at + 9 {
            return false;
        }
        let t = u64::from_be_bytes(avail[at..at + 8].try_into().expect("8 bytes"));
        let ok = matches!(parse(&avail[at + 8..], &mut self.cat), Parse::Frame(_));
        ok && self.plausible(t)
    }

    /// The next record, or None at the end of the data.
    pub fn next_record(&mut self) -> io::Result<Option<Record>> {
        Ok(if self.advance()? {
            self.rec.take()
        } else {
            None
        })
    }

    /// The next record, lent: [`Self::next_record`] without moving the
    /// record (and its typed message) out of the reader.
    pub fn next_ref(&mut self) -> io::Result<Option<&Record>> {
        Ok(if self.advance()? {
            self.rec.as_ref()
        } else {
            None
        })
    }

    /// Reads the next record into `self.rec`; false at the end of the data.
    fn advance(&mut self) -> io::Result<bool> {
        loop {
            self.win.fill(2 * MAX_RECORD)?;
            let avail = self.win.data().len();
            if avail == 0 {
                return Ok(false);
            }
            if avail < 9 {
                self.skip_corrupt(avail);
                continue;
            }
            let d = self.win.data();
            let t_us = u64::from_be_bytes(d[..8].try_into().expect("8 bytes"));
            let expected = !self.sync.in_corrupt;
            let step = match parse(&d[8..], &mut self.cat) {
                // the record is built in place in the reader, field by
                // field (a boxed copy per frame was 5 % of a replay; a
                // whole record moved into place, its message moved into
                // the record, two 300-byte copies a frame more)
                Parse::Frame(f) if expected || self.plausible(t_us) => {
                    let rec = self.rec.get_or_insert_with(Record::empty);
                    rec.t_us = t_us;
                    rec.version = f.version;
                    rec.system_id = f.system_id;
                    rec.component_id = f.component_id;
                    rec.seq = f.seq;
                    rec.message_id = f.message_id;
                    rec.signed = f.signed;
                    f.decode_into(&mut rec.message);
                    let len = f.len;
                    // the name the frame check looked up with the CRC_EXTRA
                    rec.name = f.name;
                    self.win.consume(8 + len);
                    self.sync.in_corrupt = false;
                    self.last_t_us = Some(t_us);
                    self.counts.count(rec.message_id, rec.name);
                    if rec.message.is_none() {
                        self.stats.undecodable += 1;
                    }
                    return Ok(true);
                }
                Parse::Frame(_) => Step::Bad,
                Parse::NeedMore => Step::NeedMore,
                Parse::Invalid(Invalid::UnknownId, len) => Step::Unknown(len),
                Parse::Invalid(..) => Step::Bad,
            };
            match step {
                Step::NeedMore if self.win.at_eof() => {
                    // a record cut off at the end
                    self.skip_corrupt(avail);
                }
                Step::Unknown(len)
                    if expected && self.plausible(t_us) && self.record_or_end_at(8 + len) =>
                {
                    self.stats.unknown_id += 1;
                    self.win.consume(8 + len);
                    self.last_t_us = Some(t_us);
                }
                _ => self.skip_corrupt(1),
            }
        }
    }
}

impl<R: Read> Iterator for TlogReader<R> {
    type Item = io::Result<Record>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_record().transpose()
    }
}

/// What the front of the buffer holds when it is not a record to return,
/// owned so the reader can move on.
enum Step {
    NeedMore,
    Unknown(usize),
    Bad,
}

/// Writes records.
pub struct TlogWriter<W: Write> {
    inner: W,
    seq: u8,
    frame: Vec<u8>,
}

impl<W: Write> TlogWriter<W> {
    /// A writer over `inner`.
    pub fn new(inner: W) -> Self {
        Self {
            inner,
            seq: 0,
            frame: Vec::with_capacity(MAX_RECORD),
        }
    }

    /// Writes one record.
    pub fn write(
        &mut self,
        t_us: u64,
        version: MavlinkVersion,
        system_id: u8,
        component_id: u8,
        message: &MavMessage,
    ) -> io::Result<()> {
        self.frame.clear();
        self.frame.extend_from_slice(&t_us.to_be_bytes());
        let header = MavHeader {
            system_id: system_id.into(),
            component_id,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        ::mavlink::write_versioned_msg(&mut self.frame, version, header, message)
            .map_err(|e| io::Error::other(e.to_string()))?;
        self.inner.write_all(&self.frame)
    }

    /// Flushes and returns the inner writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.inner.flush()?;
        Ok(self.inner)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mavlink::dialect::{HEARTBEAT_DATA, RAW_IMU_DATA};

    fn log(n: usize) -> Vec<u8> {
        let mut w = TlogWriter::new(Vec::new());
        for k in 0..n {
            let t = 1_700_000_000_000_000 + k as u64 * 5000;
            let v = if k % 2 == 0 {
                MavlinkVersion::V1
            } else {
                MavlinkVersion::V2
            };
            let msg = if k % 10 == 0 {
                MavMessage::HEARTBEAT(HEARTBEAT_DATA::default())
            } else {
                MavMessage::RAW_IMU(RAW_IMU_DATA {
                    time_usec: k as u64,
                    xacc: k as i16,
                    ..Default::default()
                })
            };
            w.write(t, v, 1, 1, &msg).unwrap();
        }
        w.finish().unwrap()
    }

    fn read_all(bytes: &[u8]) -> (Vec<Record>, TlogStats) {
        let mut r = TlogReader::new(bytes);
        let recs: Vec<Record> = (&mut r).map(|x| x.unwrap()).collect();
        (recs, r.stats().clone())
    }

    #[test]
    fn round_trip_keeps_timestamps_and_counts() {
        let (recs, st) = read_all(&log(100));
        assert_eq!(recs.len(), 100);
        assert_eq!(st.read, 100);
        assert_eq!(st.corrupt, 0);
        assert_eq!(st.by_type["HEARTBEAT"], 10);
        assert_eq!(st.by_type["RAW_IMU"], 90);
        assert_eq!(recs[3].t_us, 1_700_000_000_000_000 + 15000);
        assert!(matches!(recs[3].message, Some(MavMessage::RAW_IMU(ref d)) if d.xacc == 3));
    }

    #[test]
    fn garbage_between_records_is_one_corrupt_stretch() {
        let good = log(20);
        let cut = good.len() / 2;
        let cut = (0..good.len()).find(|&i| {
            i >= cut
                && TlogReader::new(&good[i..])
                    .next()
                    .is_some_and(|r| r.is_ok())
                && {
                    let mut rr = TlogReader::new(&good[i..]);
                    rr.next_record().unwrap().is_some() && rr.stats().corrupt == 0
                }
        });
        let cut = cut.unwrap();
        let mut bad = good[..cut].to_vec();
        bad.extend_from_slice(&[0xFE, 0x00, 0x13, 0x37, 0xFD, 0xFD, 0x42, 0x00, 0x99]);
        bad.extend_from_slice(&good[cut..]);
        let (recs, st) = read_all(&bad);
        assert_eq!(recs.len(), 20);
        assert_eq!(st.corrupt, 1);
        assert_eq!(st.corrupt_bytes, 9);
    }

    #[test]
    fn cut_record_at_the_end_is_counted_not_fatal() {
        let good = log(10);
        let (recs, st) = read_all(&good[..good.len() - 5]);
        assert_eq!(recs.len(), 9);
        assert_eq!(st.corrupt, 1);
        assert!(st.corrupt_bytes > 0);
    }

    #[test]
    fn arbitrary_bytes_never_panic() {
        let mut x: u64 = 12345;
        let junk: Vec<u8> = (0..20000)
            .map(|_| {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
                (x >> 56) as u8
            })
            .collect();
        let (recs, st) = read_all(&junk);
        // random bytes almost never hold a checked frame: nearly all of it is skipped, counted
        assert!(recs.len() < 3, "{} records from noise", recs.len());
        assert!(st.corrupt_bytes as usize >= junk.len() - MAX_RECORD * recs.len());
        assert!(st.corrupt >= 1);
    }
}
