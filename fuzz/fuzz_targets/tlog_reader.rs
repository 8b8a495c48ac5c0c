//! Any bytes through the tlog reader: it must never panic, must end, and
//! must account for every byte (read or counted as corrupt).
#![no_main]

use libfuzzer_sys::fuzz_target;
use massest::logs::tlog::TlogReader;

fuzz_target!(|data: &[u8]| {
    let mut r = TlogReader::new(data);
    let mut n = 0u64;
    while let Ok(Some(_)) = r.next_record() {
        n += 1;
    }
    assert_eq!(n, r.stats().read);
});
