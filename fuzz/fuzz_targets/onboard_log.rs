//! Any bytes as a ULog file or a DataFlash log (the first byte chooses;
//! the rest follows the format's header): the readers must never panic,
//! must end, must count every record they hand over, and the whole replay
//! path (topics and messages to events, gate, driver) must never panic
//! and give only finite estimates.
#![no_main]

use libfuzzer_sys::fuzz_target;
use massest::logs::dataflash::DataFlashReader;
use massest::logs::ulog::{Item, UlogReader};
use massest::replay::replay;
use massest::settings;

const ULOG_HEADER: [u8; 16] = *b"ULog\x01\x12\x35\x01\x00\x00\x00\x00\x00\x00\x00\x00";
/// The FMT of FMT, as ArduPilot writes it first.
fn dataflash_header() -> Vec<u8> {
    let mut h = vec![0xA3, 0x95, 0x80, 0x80, 89];
    let mut pad = |s: &str, n: usize| {
        let mut b = s.as_bytes().to_vec();
        b.resize(n, 0);
        h.extend(b);
    };
    pad("FMT", 4);
    pad("BBnNZ", 16);
    pad("Type,Length,Name,Format,Columns", 64);
    h
}

fuzz_target!(|data: &[u8]| {
    let Some((&choice, rest)) = data.split_first() else { return };
    let mut bytes = if choice & 1 == 0 { ULOG_HEADER.to_vec() } else { dataflash_header() };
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
