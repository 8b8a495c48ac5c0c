//! Any bytes as a ULog file or a DataFlash log (the first byte chooses;
//! the rest follows the format's header): the readers must never panic,
//! must end, must count every record they hand over, and the whole replay
//! path (topics and messages to events, gate, driver) must never panic
//! and give only finite estimates.
#![no_main]

use libfuzzer_sys::fuzz_target;
use massest::logs::dataflash::DataFlashReader;
use massest::logs::dataflash::writer::DataFlashWriter;
use massest::logs::ulog::writer::UlogWriter;
use massest::logs::ulog::{Item, UlogReader};
use massest::replay::replay;
use massest::settings;

/// What the writers put first: the ULog header and flag bits, or the
/// DataFlash FMT of FMT.
fn header(ulog: bool) -> Vec<u8> {
    if ulog {
        UlogWriter::new(Vec::new(), 0).and_then(|w| w.finish())
    } else {
        DataFlashWriter::new(Vec::new()).and_then(|w| w.finish())
    }
    .expect("in memory")
}

fuzz_target!(|data: &[u8]| {
    let Some((&choice, rest)) = data.split_first() else { return };
    let mut bytes = header(choice & 1 == 0);
    bytes.extend_from_slice(rest);
    if choice & 1 == 0 {
        let mut r = UlogReader::new(&bytes[..]).expect("a ULog header");
        let mut n = 0u64;
        while let Ok(Some(item)) = r.next_item() {
            if let Item::Data { sub, payload, .. } = item {
                assert_eq!(payload.len(), sub.layout.size);
                n += 1;
            }
        }
        assert_eq!(n, r.stats().read);
    } else {
        let mut r = DataFlashReader::new(&bytes[..]);
        let mut n = 0u64;
        while let Ok(Some(item)) = r.next_item() {
            if let massest::logs::dataflash::Item::Record { fmt, payload } = item {
                assert_eq!(payload.len() + 3, fmt.length);
            }
            n += 1;
        }
        assert_eq!(n, r.stats().read);
    }
    let cfg = settings::replay(&settings::defaults());
    if let Ok(s) = replay(&bytes[..], "fuzz", &cfg, None, |row| {
        assert!(row.t_s.is_finite());
    }) {
        assert!(s.mass_kg.is_none_or(f64::is_finite));
        assert!(s.alerts.is_empty(), "no calibration, no alert");
    }
});
