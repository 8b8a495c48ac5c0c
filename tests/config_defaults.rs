//! `config/massest.toml` is the one source of defaults: every key must be
//! in it (serde has no default of its own), every decision key reaches the
//! library's settings (no number on the Rust side overrides it), and no
//! settings struct has a `Default` of its own.

use massest::config::{Config, DEFAULTS_TOML};
use massest::settings;

/// `(section, key, value)` of every `key = value` line of the embedded file.
fn keys() -> Vec<(String, String, String)> {
    let mut section = String::new();
    let mut out = Vec::new();
    for line in DEFAULTS_TOML.lines().map(str::trim) {
        if line.starts_with('[') {
            section = line.trim_matches(|c| c == '[' || c == ']').to_string();
        } else if let Some((k, v)) = line.split_once(" = ").filter(|_| !line.starts_with('#')) {
            out.push((section.clone(), k.to_string(), v.to_string()));
        }
    }
    out
}

fn with_line(section: &str, key: &str, new: Option<&str>) -> String {
    let mut cur = String::new();
    let mut out = String::new();
    for line in DEFAULTS_TOML.lines() {
        let t = line.trim();
        if t.starts_with('[') {
            cur = t.trim_matches(|c| c == '[' || c == ']').to_string();
        }
        if cur == section && t.starts_with(&format!("{key} = ")) {
            if let Some(v) = new {
                out += &format!("{key} = {v}\n");
            }
            continue;
        }
        out += line;
        out += "\n";
    }
    out
}

fn library_settings(c: &Config) -> String {
    format!("{:?} {:?}", settings::reader(c), settings::driver(c))
}

#[test]
fn the_embedded_file_parses_to_the_embedded_defaults() {
    assert_eq!(
        Config::from_toml_str(DEFAULTS_TOML).unwrap(),
        Config::embedded()
    );
    assert!(keys().len() >= 43, "{}", keys().len());
}

/// GIVEN the embedded file without one key WHEN parsed alone THEN it is
/// refused, naming the key: the Rust side has no default to fall back on.
#[test]
fn every_key_is_required() {
    for (section, key, _) in keys() {
        let e = Config::from_toml_str(&with_line(&section, &key, None))
            .expect_err(&format!("{section}.{key} has a default outside the file"));
        assert!(e.to_string().contains(&key), "{section}.{key}: {e}");
    }
}

/// GIVEN one decision key changed WHEN mapped onto the library's settings
/// THEN they change: the value used is the file's, not a copy.
#[test]
fn every_decision_key_reaches_the_settings() {
    let base = library_settings(&Config::embedded());
    let decision = ["input", "alerts", "estimator", "vehicle", "calibration"];
    let mut checked = 0;
    for (section, key, value) in keys() {
        let numeric = value.parse::<f64>().ok();
        if !decision.contains(&section.as_str()) || numeric.is_none() {
            continue;
        }
        let v = numeric.unwrap();
        let new = if value.contains('.') || value.contains('e') {
            format!("{:?}", if v == 0.0 { 0.1 } else { v * 1.05 })
        } else {
            format!("{}", v as i64 + 1)
        };
        let c = Config::from_toml_str(&with_line(&section, &key, Some(&new)))
            .unwrap_or_else(|e| panic!("{section}.{key} = {new}: {e}"));
        assert_ne!(
            library_settings(&c),
            base,
            "{section}.{key} = {new} changed nothing: a second copy of its default?"
        );
        checked += 1;
    }
    assert!(checked >= 27, "{checked}");
}

/// No settings struct of the library defaults itself.
#[test]
fn no_settings_struct_has_a_default_of_its_own() {
    let structs = [
        "DetectorConfig",
        "GateConfig",
        "DecoderConfig",
        "ReaderConfig",
        "PipelineConfig",
        "CalibrateConfig",
        "DriverConfig",
        "ReplayConfig",
        "SegmentConfig",
    ];
    let mut stack = vec![std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("src")];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            let text = std::fs::read_to_string(&p).unwrap();
            for s in structs {
                assert!(
                    !text.contains(&format!("impl Default for {s}")),
                    "{}: a default of {s}",
                    p.display()
                );
                assert!(
                    !text.contains(&format!(
                        "#[derive(Debug, Clone, Default, PartialEq)]\npub struct {s}"
                    )),
                    "{}: a derived default of {s}",
                    p.display()
                );
            }
        }
    }
}

/// GIVEN the embedded file with one key just below the limit a rule sets
/// it (where its range allows that value) WHEN parsed THEN refused,
/// naming the key and the rule: a file that loads is one every command
/// runs on.
#[test]
fn every_rule_broken_alone_is_refused_naming_the_key() {
    use massest::config::keys;
    let base = Config::embedded();
    let mut checked = 0;
    for r in keys::rules() {
        let k = keys::key(r.key).unwrap();
        let limit = (r.limit)(&base);
        let below = if k.integer { limit - 1.0 } else { limit * 0.99 };
        if !k.contains(below) {
            continue;
        }
        let (section, key) = r.key.split_once('.').unwrap();
        let v = if k.integer {
            format!("{}", below as i64)
        } else {
            format!("{below:?}")
        };
        let e = Config::from_toml_str(&with_line(section, key, Some(&v)))
            .expect_err(&format!(
                "{} = {v} breaks {} >= {}",
                r.key, r.key, r.relation
            ))
            .to_string();
        assert!(
            e.contains(r.key) && e.contains(&r.relation),
            "{} = {v}: {e}",
            r.key
        );
        checked += 1;
    }
    // input.max_rate_hz >= input.min_rate_hz cannot be broken alone at the
    // default min_rate_hz, 20 Hz, the bottom of max_rate_hz's range
    assert!(checked >= 3, "{checked}");
}
