//! The logs massest reads, recognised by their content: MAVLink telemetry
//! logs (`.tlog`, [`tlog`]), PX4 ULog ([`ulog`]) and
//! ArduPilot DataFlash ([`dataflash`]). Each reader counts what it saw in
//! one [`RecordStats`], so a summary reads alike whatever the format.

pub mod dataflash;
pub mod format;
pub mod id_counts;
pub mod simulated;
pub mod simulated_vertical;
pub mod tlog;
pub mod ulog;
pub mod window;

pub use format::{LogFormat, SNIFF_BYTES};

use serde::Serialize;
use std::collections::BTreeMap;

/// What a log reader saw, in any format.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct RecordStats {
    /// Records read: checked MAVLink frames (v1 and v2, any system), ULog
    /// data records, DataFlash records (FMT included, as pymavlink counts).
    pub read: u64,
    /// Stretches of bytes skipped to resynchronise (a cut-off tail is one).
    pub corrupt: u64,
    /// Bytes in those stretches.
    pub corrupt_bytes: u64,
    /// Records skipped whole for an unknown id (MAVLink message id, ULog
    /// msg_id without a subscription, DataFlash type without a FMT).
    pub unknown_id: u64,
    /// Records read whose payload did not decode (MAVLink), or whose size
    /// did not match their format (ULog, DataFlash).
    pub undecodable: u64,
    /// Onboard-log records of a message or topic read whose format lacks a
    /// field needed (decoding misses, not sensor NaNs), as the ingest's
    /// decoder counted them; 0 from a reader alone.
    pub missing_fields: u64,
    /// Records per type: MAVLink message name, ULog topic (`name`, or
    /// `name[multi_id]` for multi_id > 0), DataFlash message name.
    pub by_type: BTreeMap<String, u64>,
    /// Dropouts the logger itself recorded (ULog), else 0.
    pub dropouts: u64,
    /// Bytes read from the source (not in a summary).
    #[serde(skip_serializing)]
    pub bytes: u64,
    /// The log's duration, s, from its span as the ingest measured it
    /// (tlog: first to last record; ULog: pyulog's, the last data
    /// timestamp minus the header's start; DataFlash: first to largest
    /// `TimeUS`); None from a reader alone.
    pub duration_s: Option<f64>,
}

impl RecordStats {
    /// Counts one record of `name`.
    pub(crate) fn count(&mut self, name: &str) {
        self.read += 1;
        match self.by_type.get_mut(name) {
            Some(n) => *n += 1,
            None => {
                self.by_type.insert(name.to_string(), 1);
            }
        }
    }
}

/// Where a reader is in its bytes: in step with the records, or in a
/// corrupt stretch (bytes skipped since the last good record, counted as
/// one stretch however long).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Resync {
    /// Inside a corrupt stretch.
    pub in_corrupt: bool,
}

impl Resync {
    /// Skips `n` bytes of `win` as corrupt.
    pub(crate) fn skip<R: std::io::Read>(
        &mut self,
        win: &mut window::Window<R>,
        stats: &mut RecordStats,
        n: usize,
    ) {
        if !self.in_corrupt {
            stats.corrupt += 1;
            self.in_corrupt = true;
        }
        stats.corrupt_bytes += n as u64;
        win.consume(n);
    }
}
