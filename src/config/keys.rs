//! The one declaration of every numeric configuration key: its unit, its
//! range, and the rules that tie it to other keys. [`Config::validate`]
//! checks them, the comments of `config/massest.toml` state them (a test
//! holds the two equal), and the tests draw valid configurations from them.
//! A rule here is a check some part of the estimator makes on its settings
//! (the segment tracker, the pipeline, the reader): stating it here refuses
//! at load a configuration that would otherwise start and never estimate.

use super::{Config, ConfigError};
use crate::drag_law::{GAMMA_END, GAMMA_MIN};
use crate::estimate::segments::{MIN_AFTER, MIN_BLOCK_SAMPLES};
use crate::units::MAX_MASS_KG;

/// One end of a range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum End {
    /// The end is a valid value.
    Closed(f64),
    /// Values up to the end are valid, the end itself is not.
    Open(f64),
}

impl End {
    /// The end's value.
    pub fn value(self) -> f64 {
        match self {
            Self::Closed(v) | Self::Open(v) => v,
        }
    }
}

/// A numeric key: its range and unit, and how to read and set it.
#[derive(Debug, Clone, Copy)]
pub struct Key {
    /// Dotted name, `section.key`.
    pub name: &'static str,
    /// Unit as the TOML comment says it.
    pub unit: &'static str,
    /// Lower end.
    pub lo: End,
    /// Upper end.
    pub hi: End,
    /// Only whole numbers (an integer type in [`Config`]).
    pub integer: bool,
    /// Its value.
    pub get: fn(&Config) -> f64,
    /// Sets it (rounded to the field's type).
    pub set: fn(&mut Config, f64),
}

impl Key {
    /// The range as the TOML comments write it: `[lo, hi]`, `(` or `)` at
    /// an open end.
    pub fn range_text(&self) -> String {
        let (open, lo) = match self.lo {
            End::Closed(v) => ('[', v),
            End::Open(v) => ('(', v),
        };
        let (close, hi) = match self.hi {
            End::Closed(v) => (']', v),
            End::Open(v) => (')', v),
        };
        format!("{open}{lo}, {hi}{close}")
    }

    /// Whether `v` is inside the range.
    pub fn contains(&self, v: f64) -> bool {
        let above = match self.lo {
            End::Closed(lo) => v >= lo,
            End::Open(lo) => v > lo,
        };
        let below = match self.hi {
            End::Closed(hi) => v <= hi,
            End::Open(hi) => v < hi,
        };
        v.is_finite() && above && below
    }
}

/// A rule tying a key to others: `key >= limit(config)`.
#[derive(Debug, Clone)]
pub struct Rule {
    /// The key it bounds from below.
    pub key: &'static str,
    /// The limit in words, e.g. `8 x estimator.solve_every_s`.
    pub relation: String,
    /// The limit's value in the configuration.
    pub limit: fn(&Config) -> f64,
    /// Why it holds.
    pub why: String,
}

/// A stick's two PWM ends are at least this far apart, us (a smaller span
/// turns PWM noise into stick).
pub const MIN_RC_SPAN_US: f64 = 100.0;

/// Field types a key may have.
trait Num: Copy {
    fn to_f64(self) -> f64;
    fn from_f64(v: f64) -> Self;
}

impl Num for f64 {
    fn to_f64(self) -> f64 {
        self
    }
    fn from_f64(v: f64) -> Self {
        v
    }
}

macro_rules! integer_num {
    ($($t:ty),*) => {$(
        impl Num for $t {
            fn to_f64(self) -> f64 {
                self as f64
            }
            fn from_f64(v: f64) -> Self {
                // saturating: a value outside the type is then outside the range
                v.round() as $t
            }
        }
    )*};
}
integer_num!(u8, u16, u32, u64);

macro_rules! key {
    ($kind:ident $sec:ident . $k:ident, $unit:literal, $lo:expr, $hi:expr) => {
        Key {
            name: concat!(stringify!($sec), ".", stringify!($k)),
            unit: $unit,
            lo: $lo,
            hi: $hi,
            integer: key!(@$kind),
            get: |c| Num::to_f64(c.$sec.$k),
            set: |c, v| c.$sec.$k = Num::from_f64(v),
        }
    };
    (@int) => {
        true
    };
    (@real) => {
        false
    };
}

use End::{Closed, Open};

/// Every numeric key, in an order where each rule's limit reads only keys
/// before the key it bounds (so a valid configuration can be drawn key by
/// key).
pub static KEYS: [Key; 38] = [
    key!(int daemon.component_id, "id", Closed(1.0), Closed(255.0)),
    key!(real daemon.no_imu_s, "s", Closed(0.5), Closed(60.0)),
    key!(real daemon.link_timeout_s, "s", Closed(1.0), Closed(60.0)),
    key!(real daemon.imu_stream_hz, "Hz", Closed(10.0), Closed(1000.0)),
    key!(real daemon.rc_stream_hz, "Hz", Closed(1.0), Closed(100.0)),
    key!(int daemon.queue_capacity, "samples", Closed(64.0), Closed(1e6)),
    key!(real daemon.log_interval_s, "s", Closed(5.0), Closed(3600.0)),
    key!(int daemon.udp_drain_ms, "ms", Closed(1.0), Closed(200.0)),
    key!(int signing.link_id, "id", Closed(0.0), Closed(255.0)),
    key!(int vehicle.system_id, "id", Closed(0.0), Closed(255.0)),
    key!(real vehicle.reference_mass_kg, "kg", Open(0.0), Closed(MAX_MASS_KG)),
    key!(int input.imu_instance, "instance", Closed(0.0), Closed(7.0)),
    key!(int input.rc_roll_channel, "channel", Closed(1.0), Closed(8.0)),
    key!(int input.rc_pitch_channel, "channel", Closed(1.0), Closed(8.0)),
    key!(int input.rc_min_us, "us", Closed(500.0), Closed(2400.0)),
    key!(int input.rc_max_us, "us", Closed(600.0), Closed(2500.0)),
    key!(real input.min_rate_hz, "Hz", Closed(20.0), Closed(2000.0)),
    key!(real input.max_rate_hz, "Hz", Closed(20.0), Closed(10000.0)),
    key!(real input.gap_periods, "sample periods", Closed(2.0), Closed(100.0)),
    key!(real input.restart_s, "s", Closed(0.01), Closed(60.0)),
    key!(int input.bias_min_samples, "samples", Closed(1.0), Closed(1e5)),
    key!(int input.rate_window, "intervals", Closed(3.0), Closed(1001.0)),
    key!(real calibration.max_rel_sd, "dimensionless", Closed(0.001), Closed(1.0)),
    key!(real alerts.max_mass_kg, "kg", Open(0.0), Closed(MAX_MASS_KG)),
    key!(real alerts.payload_step_kg, "kg", Open(0.0), Closed(10.0)),
    key!(real alerts.confidence, "dimensionless", Closed(0.5), Closed(0.999_999)),
    key!(real alerts.false_alarms_per_hour, "1/h", Closed(1e-6), Closed(100.0)),
    key!(int alerts.land_hold_solves, "solves", Closed(1.0), Closed(10.0)),
    key!(real alerts.land_repeat_s, "s", Closed(1.0), Closed(60.0)),
    key!(real alerts.land_max_rel_sd, "dimensionless", Closed(0.001), Closed(1.0)),
    key!(real estimator.solve_every_s, "s", Closed(0.5), Closed(5.0)),
    key!(real estimator.min_segment_s, "s", Closed(5.0), Closed(60.0)),
    key!(real estimator.window_s, "s", Closed(10.0), Closed(300.0)),
    key!(real estimator.max_segment_s, "s", Closed(30.0), Closed(3600.0)),
    key!(real estimator.hac_s, "s", Closed(0.0), Closed(60.0)),
    key!(int estimator.instrument_refits, "refits", Closed(1.0), Closed(8.0)),
    key!(real estimator.drag_exponent, "dimensionless", Closed(GAMMA_MIN), Open(GAMMA_END)),
    key!(real estimator.ekf_q_a, "1/s^2 per sample", Closed(0.0), Closed(1e-2)),
];

/// Every cross-key rule: each is a check the estimator makes on its
/// settings, refused here at load instead of by a pipeline that never starts.
pub fn rules() -> Vec<Rule> {
    vec![
        Rule {
            key: "input.rc_max_us",
            relation: format!("input.rc_min_us + {MIN_RC_SPAN_US}"),
            limit: |c| f64::from(c.input.rc_min_us) + MIN_RC_SPAN_US,
            why: format!("a stick's PWM ends are at least {MIN_RC_SPAN_US} us apart"),
        },
        Rule {
            key: "input.max_rate_hz",
            relation: "input.min_rate_hz".into(),
            limit: |c| c.input.min_rate_hz,
            why: "the accepted IMU rates run from min_rate_hz to max_rate_hz".into(),
        },
        Rule {
            key: "estimator.solve_every_s",
            relation: format!("{MIN_BLOCK_SAMPLES} / input.min_rate_hz"),
            limit: |c| MIN_BLOCK_SAMPLES as f64 / c.input.min_rate_hz,
            why: format!(
                "a block holds at least {MIN_BLOCK_SAMPLES} IMU samples at the slowest accepted rate"
            ),
        },
        Rule {
            key: "estimator.min_segment_s",
            relation: format!("{MIN_AFTER} x estimator.solve_every_s"),
            limit: |c| MIN_AFTER as f64 * c.estimator.solve_every_s,
            why: format!("the change scan needs {MIN_AFTER} blocks after a change"),
        },
        Rule {
            key: "estimator.window_s",
            relation: format!("{} x estimator.solve_every_s", MIN_AFTER + 1),
            limit: |c| (MIN_AFTER + 1) as f64 * c.estimator.solve_every_s,
            why: format!(
                "the change scan looks back over more than the {MIN_AFTER} blocks a change needs after it"
            ),
        },
        Rule {
            key: "estimator.window_s",
            relation: "estimator.min_segment_s".into(),
            limit: |c| c.estimator.min_segment_s,
            why: "a flight's first segment is published within the change scan's window".into(),
        },
        Rule {
            key: "estimator.max_segment_s",
            relation: "estimator.window_s".into(),
            limit: |c| c.estimator.window_s,
            why: "one estimate holds at least the change scan's window".into(),
        },
    ]
}

/// The key named `name`.
pub fn key(name: &str) -> Option<&'static Key> {
    KEYS.iter().find(|k| k.name == name)
}

/// The values `key` may take given the keys before it: its range, raised
/// by every rule on it (the lower end, and whether it is open).
pub fn allowed(key: &Key, cfg: &Config) -> (End, End) {
    let lo = rules()
        .iter()
        .filter(|r| r.key == key.name)
        .map(|r| (r.limit)(cfg))
        .fold(key.lo, |lo, limit| {
            if limit > lo.value() {
                End::Closed(limit)
            } else {
                lo
            }
        });
    (lo, key.hi)
}

/// Checks every range, then every rule; the first failure, naming the key.
pub fn check(cfg: &Config) -> Result<(), ConfigError> {
    for k in &KEYS {
        let v = (k.get)(cfg);
        if !k.contains(v) {
            return Err(ConfigError::Range {
                key: k.name,
                value: v.to_string(),
                range: k.range_text(),
            });
        }
    }
    for r in rules() {
        let k = key(r.key).expect("every rule bounds a declared key (tested)");
        let (v, limit) = ((k.get)(cfg), (r.limit)(cfg));
        if v < limit {
            return Err(ConfigError::Rule {
                key: r.key,
                value: v.to_string(),
                relation: r.relation,
                limit: format!("{limit} {}", k.unit),
                why: r.why,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_rule_bounds_a_declared_key_after_the_keys_it_reads() {
        for r in rules() {
            let at = KEYS.iter().position(|k| k.name == r.key);
            assert!(at.is_some(), "{}", r.key);
            // the limit changes only with keys declared before the key
            let base = Config::embedded();
            let before = (r.limit)(&base);
            for k in &KEYS[at.unwrap()..] {
                let mut c = base.clone();
                let other = if k.contains(k.hi.value()) { k.hi } else { k.lo };
                (k.set)(&mut c, other.value());
                assert_eq!(
                    (r.limit)(&c),
                    before,
                    "{} reads {}, declared after it",
                    r.key,
                    k.name
                );
            }
        }
    }

    #[test]
    fn ranges_are_written_as_the_comments_write_them() {
        assert_eq!(
            key("estimator.drag_exponent").unwrap().range_text(),
            "[-1, 0.95)"
        );
        assert_eq!(key("alerts.max_mass_kg").unwrap().range_text(), "(0, 100]");
        assert_eq!(
            key("alerts.false_alarms_per_hour").unwrap().range_text(),
            "[0.000001, 100]"
        );
    }

    #[test]
    fn a_short_first_segment_is_refused_naming_the_rule() {
        let mut c = Config::embedded();
        c.estimator.min_segment_s = 5.0;
        let e = check(&c).unwrap_err().to_string();
        assert_eq!(
            e,
            "configuration key estimator.min_segment_s: 5 must be >= 8 x estimator.solve_every_s (8 s): the change scan needs 8 blocks after a change"
        );
    }
}
