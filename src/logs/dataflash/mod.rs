//! ArduPilot DataFlash (`.bin`) logs: the reader ([`reader`], counting as
//! pymavlink's DFReader counts), the format characters ([`format`]), the
//! messages massest uses ([`messages`]) and a writer ([`writer`]).

pub mod format;
pub mod header;
pub mod messages;
pub mod reader;
pub mod thrust;
pub mod writer;

pub use header::{FMT_LEN, FMT_TYPE, HEAD1, HEAD2};
pub use messages::DataFlashDecoder;
pub use reader::{DataFlashReader, Item};

use crate::logs::RecordStats;
use crate::mavlink::decode::{DecodeCounters, DecoderConfig, Event};
use std::io::{self, Read};

/// What reading a DataFlash log saw.
#[derive(Debug, Clone, PartialEq)]
pub struct DataFlashRead {
    /// Records.
    pub stats: RecordStats,
    /// What the message decoder dropped.
    pub decode: DecodeCounters,
    /// The first record's time and the largest, us since boot (`TimeUS`,
    /// or `TimeMS` x 1000).
    pub span_us: Option<(u64, u64)>,
}

/// Reads a DataFlash log and calls `on_event` with every event massest
/// uses, in file order, with its record's time (`TimeUS`, or `TimeMS` in
/// ArduCopter 3.2 and 3.3) in us since the first timed record's. A record
/// without a time column (3.2's EV and MODE) happens at the latest time
/// read before it, or at 0 before any: its place in the file is its time,
/// as for pymavlink.
pub fn read_events<R: Read>(
    r: R,
    cfg: DecoderConfig,
    mut on_event: impl FnMut(u64, Event),
) -> io::Result<DataFlashRead> {
    let mut reader = DataFlashReader::new(r);
    let mut decoder = DataFlashDecoder::new(cfg);
    let mut span: Option<(u64, u64)> = None;
    // the latest record time, us since the first
    let mut latest = 0;
    while let Some(item) = reader.next_item()? {
        match item {
            Item::Format(f) => decoder.defined(f),
            Item::Record { fmt, payload } => {
                let own = fmt.time_us(payload);
                if let Some(t_us) = own {
                    let (first, _) =
                        *span.insert(span.map_or((t_us, t_us), |(a, b)| (a, b.max(t_us))));
                    latest = t_us.saturating_sub(first);
                }
                if let Some(ev) = decoder.decode(fmt, payload, own) {
                    on_event(latest, ev);
                }
            }
        }
    }
    Ok(DataFlashRead {
        stats: reader.stats(),
        decode: decoder.counters,
        span_us: span,
    })
}
