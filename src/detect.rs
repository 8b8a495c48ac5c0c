//! Payload-change and land-now decisions, with stated confidence and hysteresis.
//!
//! Pure: a time, the current segment's mass and the changes the segment
//! scan decided in, alerts out. With `z` the one-sided normal quantile of
//! the confidence:
//!
//! - payload change: decided upstream, by the change scan at the
//!   configured false-alarm rate ([`crate::estimate::change`]) or by the
//!   comparison of a new flight's first segment with the last flight's;
//!   here it only becomes a warning that states the change, its sd and the
//!   new mass, once per change;
//! - land now: `m - z sd > limit` for `hold` consecutive evaluations on the
//!   mass the caller gives for it (the segment's; right after a change,
//!   the segment without its first block, so that the block the scan
//!   picked as the change time does not decide); then repeated every
//!   `repeat_s` while it holds, and re-armed once it fails;
//! - no land-now decision while the relative sd exceeds `max_rel_sd`
//!   (too little excitation). That is information about the estimate, not
//!   an alert: it is a state ([`Detector::too_little_manoeuvring`]) that
//!   the outputs, the status file and a replay's summary carry, never a
//!   STATUSTEXT (a pilot flying a hover would get one per segment).

use crate::drag_law::MassEstimate;
use crate::estimate::fuse::Gaussian;
pub use crate::signal::normal::normal_quantile;
use serde::Serialize;

/// Detector settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectorConfig {
    /// Land-now limit, kg.
    pub max_mass_kg: f64,
    /// Smallest change reported as a payload change, kg.
    pub payload_step_kg: f64,
    /// Confidence of the land-now decision, 0..1.
    pub confidence: f64,
    /// Consecutive evaluations the land-now condition must hold.
    pub hold: u32,
    /// Repeat period of the land-now alert, s.
    pub repeat_s: f64,
    /// Largest relative sd at which land-now decisions are made.
    pub max_rel_sd: f64,
}

/// How serious an alert is (MAVLink STATUSTEXT severities).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "UPPERCASE")]
pub enum Severity {
    /// Land now.
    Critical,
    /// A payload change.
    Warning,
    /// Information (a calibration flight, the daemon's state).
    Info,
}

/// One alert.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Alert {
    /// Time, s.
    pub t_s: f64,
    /// Severity.
    pub severity: Severity,
    /// Text, at most 50 characters (a STATUSTEXT).
    pub text: String,
}

/// A payload change as decided upstream.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadChange {
    /// Change of mass, kg.
    pub delta_kg: f64,
    /// Its sd, kg.
    pub delta_sd_kg: f64,
    /// Mass after it, kg.
    pub mass_kg: f64,
}

/// The detector's state.
#[derive(Debug, Clone, PartialEq)]
pub struct Detector {
    cfg: DetectorConfig,
    z: f64,
    land_count: u32,
    last_land_s: Option<f64>,
    low_excitation: bool,
}

impl Detector {
    /// A detector.
    pub fn new(cfg: DetectorConfig) -> Self {
        Self {
            z: normal_quantile(cfg.confidence.clamp(0.5, 0.999_999)),
            cfg,
            land_count: 0,
            last_land_s: None,
            low_excitation: false,
        }
    }

    /// The settings.
    pub fn config(&self) -> &DetectorConfig {
        &self.cfg
    }

    /// The latest estimate evaluated was too uncertain for a land-now
    /// decision (its relative sd above `max_rel_sd`): the flight manoeuvres
    /// too little for a mass of that precision.
    pub fn too_little_manoeuvring(&self) -> bool {
        self.low_excitation
    }

    /// A payload change decided now: its warning (None when it is smaller
    /// than the smallest change worth reporting).
    pub fn payload(&self, t_s: f64, c: &PayloadChange) -> Option<Alert> {
        (c.delta_kg.abs() >= self.cfg.payload_step_kg).then(|| {
            alert(
                t_s,
                Severity::Warning,
                format!(
                    "Payload {:+.3} kg (+-{:.3}), mass {:.3} kg",
                    c.delta_kg, c.delta_sd_kg, c.mass_kg
                ),
            )
        })
    }

    /// A loss of thrust decided now (thrust per command changed by
    /// `change`, relative, with its variance; the motors' shares moved):
    /// its warning, which says it is not a payload.
    pub fn thrust_loss(&self, t_s: f64, change: Gaussian) -> Alert {
        alert(
            t_s,
            Severity::Warning,
            format!(
                "Thrust loss {:+.0} % (+-{:.0}), not a payload",
                100.0 * change.mean,
                100.0 * change.sd()
            ),
        )
    }

    /// Evaluates the land-now condition on `est` (None: no estimate now,
    /// which decides nothing and resets the hold counter).
    pub fn evaluate(&mut self, t_s: f64, est: Option<MassEstimate>) -> Vec<Alert> {
        let mut out = Vec::new();
        let Some(e) = est.filter(|e| e.mass.is_finite() && e.var.is_finite() && e.mass > 0.0)
        else {
            self.land_count = 0;
            return out;
        };
        let sd = e.sd();
        self.low_excitation = sd / e.mass > self.cfg.max_rel_sd;
        if self.low_excitation {
            self.land_count = 0;
            return out;
        }
        if e.mass - self.z * sd > self.cfg.max_mass_kg {
            self.land_count += 1;
            let due = self
                .last_land_s
                .is_none_or(|t| t_s - t >= self.cfg.repeat_s - 1e-9);
            if self.land_count >= self.cfg.hold && due {
                self.last_land_s = Some(t_s);
                out.push(alert(
                    t_s,
                    Severity::Critical,
                    format!(
                        "LAND NOW: mass {:.2} kg > limit {:.2} kg",
                        e.mass, self.cfg.max_mass_kg
                    ),
                ));
            }
        } else {
            self.land_count = 0;
            self.last_land_s = None;
        }
        out
    }
}

fn alert(t_s: f64, severity: Severity, mut text: String) -> Alert {
    text.truncate(50);
    Alert {
        t_s,
        severity,
        text,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn est(mass: f64, sd: f64) -> Option<MassEstimate> {
        Some(MassEstimate { mass, var: sd * sd })
    }

    /// GIVEN an unchanged flight below the limit WHEN evaluated for minutes THEN nothing is raised.
    #[test]
    fn unchanged_flight_raises_nothing() {
        let mut d = Detector::new(crate::settings::detector(&crate::settings::defaults()));
        for k in 0..600 {
            let wobble = 0.004 * ((k as f64) * 0.7).sin();
            assert!(d.evaluate(k as f64, est(0.455 + wobble, 0.006)).is_empty());
        }
    }

    /// GIVEN a mass above the limit WHEN it holds THEN LAND NOW after `hold`
    /// evaluations, repeated every 5 s, re-armed after it clears.
    #[test]
    fn land_now_holds_repeats_and_rearms() {
        let mut d = Detector::new(crate::settings::detector(&crate::settings::defaults()));
        let mut all = Vec::new();
        for k in 0..20 {
            all.extend(d.evaluate(k as f64, est(0.582, 0.006)));
        }
        assert_eq!(
            all.iter().map(|a| a.t_s).collect::<Vec<_>>(),
            vec![1.0, 6.0, 11.0, 16.0]
        );
        assert!(all.iter().all(|a| a.severity == Severity::Critical));
        assert!(all[0].text.starts_with("LAND NOW") && all[0].text.len() <= 50);
        assert!(d.evaluate(20.0, est(0.50, 0.006)).is_empty());
        assert!(d.evaluate(21.0, est(0.60, 0.006)).is_empty(), "hold again");
        assert_eq!(d.evaluate(22.0, est(0.60, 0.006)).len(), 1);
    }

    /// GIVEN a decided change WHEN reported THEN the warning states the
    /// change, its sd and the new mass within 50 characters; a change
    /// below the step is not reported.
    #[test]
    fn payload_warning_text() {
        let d = Detector::new(crate::settings::detector(&crate::settings::defaults()));
        let c = PayloadChange {
            delta_kg: 0.057,
            delta_sd_kg: 0.012,
            mass_kg: 0.512,
        };
        let a = d.payload(3.0, &c).unwrap();
        assert_eq!(a.text, "Payload +0.057 kg (+-0.012), mass 0.512 kg");
        assert_eq!(a.severity, Severity::Warning);
        let small = PayloadChange {
            delta_kg: -0.03,
            ..c
        };
        assert!(d.payload(3.0, &small).is_none());
    }

    /// GIVEN an estimate too uncertain for a decision WHEN evaluated THEN
    /// no alert of any kind, and the state says so until a certain one.
    #[test]
    fn uncertain_estimates_decide_nothing_and_are_a_state_not_an_alert() {
        let mut d = Detector::new(crate::settings::detector(&crate::settings::defaults()));
        assert!(!d.too_little_manoeuvring());
        assert!(d.evaluate(0.0, est(0.9, 0.2)).is_empty());
        assert!(d.too_little_manoeuvring());
        assert!(d.evaluate(1.0, est(0.9, 0.2)).is_empty());
        assert!(d.evaluate(2.0, None).is_empty());
        assert!(d.evaluate(3.0, est(f64::NAN, 0.01)).is_empty());
        assert!(d.evaluate(4.0, est(0.5, 0.005)).is_empty());
        assert!(!d.too_little_manoeuvring());
    }
}
