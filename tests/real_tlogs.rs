//! The two real ArduCopter logs of the shared data (not committed: read
//! from `../shared/data/real-tlogs/` beside the checkout) must be read
//! exactly as pymavlink reads them: the same frame count and per-type
//! counts (tests/data/real_tlogs_pymavlink.json, made with pymavlink).

use massest::logs::tlog::TlogReader;
use std::path::PathBuf;

/// The shared data directory: part of the test, so a missing one is a
/// failure, not a skip.
fn shared_dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/real-tlogs");
    assert!(
        d.is_dir(),
        "{} is not there (the shared data must be)",
        d.display()
    );
    d
}

/// A log of the shared data, opened; missing, a failure naming it.
fn open(dir: &std::path::Path, name: &str) -> std::fs::File {
    let p = dir.join(name);
    std::fs::File::open(&p)
        .unwrap_or_else(|e| panic!("{}: {e} (the shared data must be there)", p.display()))
}

#[test]
fn real_logs_are_read_as_pymavlink_reads_them() {
    let dir = shared_dir();
    let expected: serde_json::Value =
        serde_json::from_str(include_str!("data/real_tlogs_pymavlink.json")).unwrap();
    for (name, exp) in expected["logs"].as_object().unwrap() {
        let file = open(&dir, name);
        let mut r = TlogReader::new(std::io::BufReader::new(file));
        let mut first = None;
        let mut last = 0;
        while let Some(rec) = r.next_record().unwrap() {
            first.get_or_insert(rec.t_us);
            last = rec.t_us;
        }
        let st = r.stats();
        assert_eq!(st.read, exp["read"].as_u64().unwrap(), "{name}");
        assert_eq!(st.corrupt, 0, "{name}");
        for (ty, n) in exp["by_type"].as_object().unwrap() {
            assert_eq!(
                st.by_type.get(ty).copied().unwrap_or(0),
                n.as_u64().unwrap(),
                "{name} {ty}"
            );
        }
        assert_eq!(
            st.by_type.len(),
            exp["by_type"].as_object().unwrap().len(),
            "{name}: {:?}",
            st.by_type.keys()
        );
        assert!(last > first.unwrap(), "{name}: timestamps kept");
    }
}
