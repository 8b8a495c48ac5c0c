//! Which format a log is, told from its first bytes. Its own file: the
//! sniff needs the ULog and DataFlash magic bytes, and those readers need
//! the counters of [`crate::logs`], so neither imports the other.

use super::{dataflash, ulog};
use serde::Serialize;

/// A log's format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LogFormat {
    /// MAVLink telemetry log: timestamped frames.
    Tlog,
    /// PX4 ULog.
    Ulog,
    /// ArduPilot DataFlash (`.bin`).
    #[serde(rename = "dataflash")]
    DataFlash,
}

/// Bytes [`LogFormat::sniff`] looks at.
pub const SNIFF_BYTES: usize = 16;

impl LogFormat {
    /// The name in a summary: "tlog", "ulog", "dataflash".
    pub fn name(self) -> &'static str {
        match self {
            Self::Tlog => "tlog",
            Self::Ulog => "ulog",
            Self::DataFlash => "dataflash",
        }
    }

    /// The format of a log from its first bytes (up to [`SNIFF_BYTES`]):
    /// ULog by its magic, DataFlash by its first record being a FMT record
    /// (0xA3 0x95 0x80), anything else is read as a tlog, whose reader says
    /// "not a log" when no frame checks out.
    pub fn sniff(prefix: &[u8]) -> Self {
        if prefix.starts_with(&ulog::MAGIC) {
            Self::Ulog
        } else if prefix.starts_with(&[dataflash::HEAD1, dataflash::HEAD2, dataflash::FMT_TYPE]) {
            Self::DataFlash
        } else {
            Self::Tlog
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_are_told_apart_by_content() {
        assert_eq!(
            LogFormat::sniff(b"ULog\x01\x12\x35\x01rest"),
            LogFormat::Ulog
        );
        assert_eq!(
            LogFormat::sniff(&[0xA3, 0x95, 0x80, 0x80, 89]),
            LogFormat::DataFlash
        );
        // a DataFlash record that is not FMT first, a tlog, nothing
        assert_eq!(LogFormat::sniff(&[0xA3, 0x95, 0x81]), LogFormat::Tlog);
        assert_eq!(
            LogFormat::sniff(&[0, 5, 0x12, 0x34, 0, 0, 0, 0, 0xFD]),
            LogFormat::Tlog
        );
        assert_eq!(LogFormat::sniff(b""), LogFormat::Tlog);
        assert_eq!(LogFormat::sniff(b"ULog"), LogFormat::Tlog);
    }
}
