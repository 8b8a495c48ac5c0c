//! PX4 ULog: the reader ([`reader`], counting as pyulog counts), format
//! flattening ([`layout`]), the topics massest uses ([`topics`]) and a
//! writer ([`writer`]) for simulated flights.

pub mod layout;
pub mod reader;
pub mod thrust_topics;
pub mod topics;
pub mod writer;

pub use reader::{Item, MAGIC, Subscription, UlogReader};
pub use topics::UlogDecoder;

use crate::logs::RecordStats;
use crate::mavlink::decode::{DecodeCounters, DecoderConfig, Event};
use std::io::{self, Read};

/// What reading a ULog file saw.
#[derive(Debug, Clone, PartialEq)]
pub struct UlogRead {
    /// Records.
    pub stats: RecordStats,
    /// What the topic decoder dropped.
    pub decode: DecodeCounters,
    /// The header's start time, us since boot.
    pub start_us: u64,
    /// The largest data timestamp, us since boot (pyulog's last timestamp).
    pub last_us: u64,
}

/// Reads a ULog file and calls `on_event` with every event massest uses,
/// in file order, with its record's time in us since the header's start
/// time (pyulog's start).
pub fn read_events<R: Read>(
    r: R,
    cfg: DecoderConfig,
    mut on_event: impl FnMut(u64, Event),
) -> io::Result<UlogRead> {
    let mut reader = UlogReader::new(r)?;
    let mut decoder = UlogDecoder::new(cfg);
    let start = reader.start_us;
    while let Some(item) = reader.next_item()? {
        match item {
            Item::Subscribed { msg_id, sub } => decoder.subscribed(msg_id, sub),
            Item::Data {
                msg_id,
                payload,
                t_us,
                ..
            } => {
                if let Some(ev) = decoder.decode(msg_id, payload, t_us) {
                    on_event(t_us.saturating_sub(start), ev);
                }
                if let Some(ev) = decoder.take_pending() {
                    on_event(t_us.saturating_sub(start), ev);
                }
            }
            Item::Parameter { name, value } => {
                if let Some(ev) = thrust_topics::parameter(&name, value) {
                    on_event(reader.last_us.saturating_sub(start), ev);
                }
            }
            Item::Dropout { .. } => {}
        }
    }
    Ok(UlogRead {
        stats: reader.stats(),
        decode: decoder.counters,
        start_us: reader.start_us,
        last_us: reader.last_us,
    })
}
