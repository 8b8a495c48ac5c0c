//! One MAVLink v1 or v2 frame from the front of a byte slice.
//!
//! The frame is checked the way a ground station checks it: start byte,
//! length, the CRC with the message's CRC_EXTRA (so an unknown message id
//! cannot be verified), v2 incompatibility flags (only signing is known),
//! and the 13-byte signature when the signed flag is set. The payload is
//! then decoded by the mavlink crate.

use super::dialect::MavMessage;
use ::mavlink::{MavlinkVersion, Message};
use std::collections::HashMap;

/// v1 start byte.
pub const STX_V1: u8 = 0xFE;
/// v2 start byte.
pub const STX_V2: u8 = 0xFD;
const SIGNED: u8 = 0x01;

/// A frame found at the front of a buffer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawFrame<'a> {
    /// v1 or v2.
    pub version: MavlinkVersion,
    /// Bytes the whole frame takes.
    pub len: usize,
    /// Sequence number.
    pub seq: u8,
    /// Sender system id.
    pub system_id: u8,
    /// Sender component id.
    pub component_id: u8,
    /// Message id.
    pub message_id: u32,
    /// Its name in the dialect (the catalogue's answer the check used).
    pub name: &'static str,
    /// Payload as sent (v2 trims trailing zeros).
    pub payload: &'a [u8],
    /// Carries a v2 signature.
    pub signed: bool,
    /// The whole frame.
    pub bytes: &'a [u8],
}

/// Why the front of a buffer is not a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Invalid {
    /// Not a start byte.
    Magic,
    /// The checksum does not match.
    Crc,
    /// A message id this dialect does not know (its CRC cannot be checked).
    UnknownId,
    /// v2 incompatibility flags other than signing.
    IncompatFlags,
}

/// The outcome of looking at the front of a buffer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Parse<'a> {
    /// A checked frame.
    Frame(RawFrame<'a>),
    /// The buffer ends inside the frame.
    NeedMore,
    /// Not a valid frame; `len` is the frame length its header claims (0 if none).
    Invalid(Invalid, usize),
}

/// What the dialect says of one message id: CRC_EXTRA and name, None
/// when it does not know the id.
type Entry = Option<(u8, &'static str)>;

/// Ids below this are looked up in a table, not hashed (every message a
/// flight log carries: hashing the id was 2 % of a replay).
const SMALL_IDS: usize = 256;

/// CRC_EXTRA and name of every message id seen so far (the dialect is
/// asked once per id).
#[derive(Debug, Default, Clone)]
pub struct Catalogue {
    /// Ids below [`SMALL_IDS`]: None until asked.
    small: Vec<Option<Entry>>,
    known: HashMap<u32, Entry>,
}

impl Catalogue {
    /// CRC_EXTRA and name of `id`, None when the dialect does not know it.
    pub fn lookup(&mut self, id: u32) -> Option<(u8, &'static str)> {
        let ask = || {
            MavMessage::default_message_from_id(id)
                .map(|m| (MavMessage::extra_crc(id), m.message_name()))
        };
        if (id as usize) < SMALL_IDS {
            if self.small.is_empty() {
                self.small = vec![None; SMALL_IDS];
            }
            *self.small[id as usize].get_or_insert_with(ask)
        } else {
            *self.known.entry(id).or_insert_with(ask)
        }
    }
}

/// The MAVLink checksum (CRC-16/MCRF4XX, the X.25 CRC) of `data` followed
/// by the message's CRC_EXTRA byte: the mavlink crate's `calculate_crc`,
/// eight bytes a step. Its byte-at-a-time table loop was 11 % of a replay
/// with estimation: each byte waits for the previous one's lookup; here
/// eight lookups of a step are independent.
pub fn crc(data: &[u8], extra: u8) -> u16 {
    let mut crc: u16 = 0xFFFF;
    let mut chunks = data.chunks_exact(8);
    for c in &mut chunks {
        let lo = c[0] ^ crc as u8;
        let hi = c[1] ^ (crc >> 8) as u8;
        crc = CRC_TABLES[7][lo as usize]
            ^ CRC_TABLES[6][hi as usize]
            ^ CRC_TABLES[5][c[2] as usize]
            ^ CRC_TABLES[4][c[3] as usize]
            ^ CRC_TABLES[3][c[4] as usize]
            ^ CRC_TABLES[2][c[5] as usize]
            ^ CRC_TABLES[1][c[6] as usize]
            ^ CRC_TABLES[0][c[7] as usize];
    }
    // the last bytes (up to seven) four, two and one at a step, the same
    // slicing, then CRC_EXTRA: byte by byte they were a third of the frame
    // check, each lookup waiting for the previous one (read where they
    // are: a copy beside CRC_EXTRA first was a call to memcpy a frame)
    let mut t = chunks.remainder();
    if let [c0, c1, c2, c3, rest @ ..] = t {
        crc = CRC_TABLES[3][(c0 ^ crc as u8) as usize]
            ^ CRC_TABLES[2][(c1 ^ (crc >> 8) as u8) as usize]
            ^ CRC_TABLES[1][*c2 as usize]
            ^ CRC_TABLES[0][*c3 as usize];
        t = rest;
    }
    if let [c0, c1, rest @ ..] = t {
        crc = CRC_TABLES[1][(c0 ^ crc as u8) as usize]
            ^ CRC_TABLES[0][(c1 ^ (crc >> 8) as u8) as usize];
        t = rest;
    }
    if let [c0] = t {
        crc = (crc >> 8) ^ CRC_TABLES[0][(crc as u8 ^ c0) as usize];
    }
    (crc >> 8) ^ CRC_TABLES[0][(crc as u8 ^ extra) as usize]
}

/// `CRC_TABLES[k][i]`: the CRC register after byte `i` (from a zero
/// register) and `k` zero bytes more, reflected polynomial 0x8408.
static CRC_TABLES: [[u16; 256]; 8] = crc_tables();

const fn crc_tables() -> [[u16; 256]; 8] {
    let mut t = [[0u16; 256]; 8];
    let mut i = 0;
    while i < 256 {
        let mut r = i as u16;
        let mut bit = 0;
        while bit < 8 {
            r = if r & 1 != 0 {
                (r >> 1) ^ 0x8408
            } else {
                r >> 1
            };
            bit += 1;
        }
        t[0][i] = r;
        i += 1;
    }
    let mut k = 1;
    while k < 8 {
        let mut i = 0;
        while i < 256 {
            let prev = t[k - 1][i];
            t[k][i] = (prev >> 8) ^ t[0][(prev & 0xFF) as usize];
            i += 1;
        }
        k += 1;
    }
    t
}

/// Looks for a frame at `buf[0]`.
pub fn parse<'a>(buf: &'a [u8], cat: &mut Catalogue) -> Parse<'a> {
    let Some(&stx) = buf.first() else {
        return Parse::NeedMore;
    };
    let (version, header) = match stx {
        STX_V1 => (MavlinkVersion::V1, 6),
        STX_V2 => (MavlinkVersion::V2, 10),
        _ => return Parse::Invalid(Invalid::Magic, 0),
    };
    if buf.len() < header {
        return Parse::NeedMore;
    }
    let plen = buf[1] as usize;
    let (incompat, seq, sys, comp, msgid) = if version == MavlinkVersion::V1 {
        (0, buf[2], buf[3], buf[4], buf[5] as u32)
    } else {
        (
            buf[2],
            buf[4],
            buf[5],
            buf[6],
            u32::from_le_bytes([buf[7], buf[8], buf[9], 0]),
        )
    };
    let signed = incompat & SIGNED != 0;
    let len = header + plen + 2 + if signed { 13 } else { 0 };
    if incompat & !SIGNED != 0 {
        return Parse::Invalid(Invalid::IncompatFlags, len);
    }
    if buf.len() < len {
        return Parse::NeedMore;
    }
    let Some((extra, name)) = cat.lookup(msgid) else {
        return Parse::Invalid(Invalid::UnknownId, len);
    };
    let crc = u16::from_le_bytes([buf[header + plen], buf[header + plen + 1]]);
    if self::crc(&buf[1..header + plen], extra) != crc {
        return Parse::Invalid(Invalid::Crc, len);
    }
    Parse::Frame(RawFrame {
        version,
        len,
        seq,
        system_id: sys,
        component_id: comp,
        message_id: msgid,
        name,
        payload: &buf[header..header + plen],
        signed,
        bytes: &buf[..len],
    })
}

impl RawFrame<'_> {
    /// The typed message; None when the payload does not decode (an enum
    /// value this dialect does not know, say) although the frame is valid.
    pub fn decode(&self) -> Option<MavMessage> {
        MavMessage::parse(self.version, self.message_id, self.payload).ok()
    }

    /// [`Self::decode`] into `slot` (None when the payload does not
    /// decode): the message is written where the caller keeps it, not
    /// moved there through a result and an option.
    #[inline]
    pub fn decode_into(&self, slot: &mut Option<MavMessage>) {
        match MavMessage::parse(self.version, self.message_id, self.payload) {
            Ok(m) => *slot = Some(m),
            Err(_) => *slot = None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mavlink::dialect::{HEARTBEAT_DATA, MavMessage};
    use ::mavlink::MavHeader;

    fn heartbeat(version: MavlinkVersion) -> Vec<u8> {
        let mut out = Vec::new();
        let header = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 7,
        };
        ::mavlink::write_versioned_msg(
            &mut out,
            version,
            header,
            &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
        )
        .unwrap();
        out
    }

    /// GIVEN byte strings of every length up to a v2 frame's WHEN their
    /// checksum is taken THEN it is the mavlink crate's.
    #[test]
    fn crc_is_the_crates() {
        let mut x: u32 = 12345;
        let bytes: Vec<u8> = (0..300)
            .map(|_| {
                x = x.wrapping_mul(1_103_515_245).wrapping_add(12345);
                (x >> 16) as u8
            })
            .collect();
        for len in 0..bytes.len() {
            for extra in [0u8, 50, 255] {
                let d = &bytes[300 - len..];
                assert_eq!(crc(d, extra), ::mavlink::calculate_crc(d, extra), "{len}");
            }
        }
    }

    /// GIVEN a message id of each range WHEN looked up twice THEN the
    /// answer is the dialect's both times.
    #[test]
    fn catalogue_answers_small_and_large_ids() {
        let mut cat = Catalogue::default();
        for _ in 0..2 {
            for id in [0u32, 27, 30, 65, 200, 255, 256, 11000, 0xFEFE] {
                let dialect = MavMessage::default_message_from_id(id)
                    .map(|m| (MavMessage::extra_crc(id), m.message_name()));
                assert_eq!(cat.lookup(id), dialect, "{id}");
            }
            assert_eq!(cat.lookup(0).map(|e| e.1), Some("HEARTBEAT"));
        }
    }

    #[test]
    fn v1_and_v2_frames_parse_and_decode() {
        let mut cat = Catalogue::default();
        for v in [MavlinkVersion::V1, MavlinkVersion::V2] {
            let bytes = heartbeat(v);
            let Parse::Frame(f) = parse(&bytes, &mut cat) else {
                panic!("no frame")
            };
            assert_eq!(
                (f.len, f.system_id, f.seq, f.message_id),
                (bytes.len(), 1, 7, 0)
            );
            assert!(matches!(f.decode(), Some(MavMessage::HEARTBEAT(_))));
        }
    }

    #[test]
    fn damage_is_classified() {
        let mut cat = Catalogue::default();
        let good = heartbeat(MavlinkVersion::V2);
        assert_eq!(parse(&good[..5], &mut cat), Parse::NeedMore);
        let mut bad_crc = good.clone();
        let last = bad_crc.len() - 1;
        bad_crc[last] ^= 0xFF;
        assert!(matches!(
            parse(&bad_crc, &mut cat),
            Parse::Invalid(Invalid::Crc, _)
        ));
        let mut flags = good.clone();
        flags[2] = 0x02;
        assert!(matches!(
            parse(&flags, &mut cat),
            Parse::Invalid(Invalid::IncompatFlags, _)
        ));
        let mut unknown = good.clone();
        unknown[7] = 0xFE;
        unknown[8] = 0xFE;
        assert!(matches!(
            parse(&unknown, &mut cat),
            Parse::Invalid(Invalid::UnknownId, _)
        ));
        assert!(matches!(
            parse(&[0x00, 1, 2], &mut cat),
            Parse::Invalid(Invalid::Magic, 0)
        ));
    }
}
