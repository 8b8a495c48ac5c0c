//! Which flight samples the thrust channel uses: a pure state machine
//! with a counter per reason a sample is left out.
//!
//! Left out: a sample without a vertical channel; any value not finite
//! (or a specific force under `g / 4`, where `ln f_z` says nothing of the
//! thrust); a motor at saturation (its actuator within
//! `saturation_margin` of 0 or 1: the command no longer says the
//! thrust, and the attitude loop is out of authority); an aggressive
//! manoeuvre (a roll or pitch rate above `max_body_rate`, or `|f_z - g|`
//! above `max_accel_dev`); the first `holdoff_s` after a segment start
//! (ground effect and take-off); a clock that goes back.

use super::config::ThrustConfig;
use crate::sample::{FlightSample, MAX_MOTORS, ThrustSource};
use crate::units::G0;
use serde::Serialize;

/// Samples left out, per reason, and samples used.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct GateCounts {
    /// Used.
    pub accepted: u64,
    /// No vertical channel on the sample.
    pub no_vertical: u64,
    /// A value not finite, or a specific force too small to take a log of.
    pub non_finite: u64,
    /// A motor at the bottom or the top of its range.
    pub saturated: u64,
    /// Body rates or vertical acceleration too large.
    pub aggressive: u64,
    /// Within the hold-off after a segment start.
    pub segment_start: u64,
    /// The sensor clock went back or stood still.
    pub clock: u64,
}

/// Why a sample is left out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reject {
    /// No vertical channel on the sample.
    NoVertical,
    /// A value not finite, or a specific force too small.
    NonFinite,
    /// A motor at the bottom or the top of its range.
    Saturated,
    /// Body rates or vertical acceleration too large.
    Aggressive,
    /// Within the hold-off after a segment start.
    SegmentStart,
    /// The sensor clock went back or stood still.
    Clock,
}

/// An accepted sample, as the blocks take it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GatedVertical {
    /// Specific force, up positive, m/s^2.
    pub specific_force: f64,
    /// Thrust fraction of each motor by the assumed curve (first `motor_count`).
    pub shares: [f64; MAX_MOTORS],
    /// Motors used.
    pub motor_count: usize,
    /// Per-motor outputs (an imbalance can be read), not a collective demand.
    pub per_motor: bool,
    /// Battery voltage, V, where streamed and finite.
    pub voltage_v: Option<f64>,
    /// The autopilot's climb rate, up positive, m/s, where streamed and finite.
    pub climb_m_s: Option<f64>,
    /// The lateral axes' specific force (roll, pitch), m/s^2: the rotors'
    /// drag, which grows with the airspeed.
    pub lateral: [f64; 2],
}

impl GatedVertical {
    /// Mean thrust fraction over the motors.
    pub fn mean_share(&self) -> f64 {
        let n = self.motor_count.max(1);
        self.shares[..n].iter().sum::<f64>() / n as f64
    }
}

/// The gate's state: the hold-off and the last sensor time.
#[derive(Debug, Clone)]
pub struct ThrustGate {
    cfg: ThrustConfig,
    holdoff_until: f64,
    last_s: Option<f64>,
    counts: GateCounts,
}

impl ThrustGate {
    /// A gate that holds off from the first sample.
    pub fn new(cfg: ThrustConfig) -> Self {
        Self {
            cfg,
            holdoff_until: f64::NEG_INFINITY,
            last_s: None,
            counts: GateCounts::default(),
        }
    }

    /// The counts so far.
    pub fn counts(&self) -> GateCounts {
        self.counts
    }

    /// The sample, accepted or with the reason it is not (and counted).
    pub fn check(&mut self, s: &FlightSample) -> Result<GatedVertical, Reject> {
        let r = self.judge(s);
        let c = &mut self.counts;
        match r {
            Ok(_) => c.accepted += 1,
            Err(Reject::NoVertical) => c.no_vertical += 1,
            Err(Reject::NonFinite) => c.non_finite += 1,
            Err(Reject::Saturated) => c.saturated += 1,
            Err(Reject::Aggressive) => c.aggressive += 1,
            Err(Reject::SegmentStart) => c.segment_start += 1,
            Err(Reject::Clock) => c.clock += 1,
        }
        r
    }

    fn judge(&mut self, s: &FlightSample) -> Result<GatedVertical, Reject> {
        let t = s.sensor_s;
        if !t.is_finite() {
            return Err(Reject::NonFinite);
        }
        let first = self.last_s.is_none();
        if self.last_s.is_some_and(|last| t <= last) {
            return Err(Reject::Clock);
        }
        self.last_s = Some(t);
        if s.new_segment || first {
            self.holdoff_until = t + self.cfg.holdoff_s;
        }
        let v = s.vertical.ok_or(Reject::NoVertical)?;
        let outputs = v.outputs();
        let f = v.specific_force;
        let rates_ok = s.axes.iter().all(|a| a.gyro.is_finite());
        if outputs.is_empty()
            || !f.is_finite()
            || f < 0.25 * G0
            || !rates_ok
            || outputs.iter().any(|x| !x.is_finite())
        {
            return Err(Reject::NonFinite);
        }
        let margin = self.cfg.saturation_margin;
        let mut shares = [0.0; MAX_MOTORS];
        for (share, &x) in shares.iter_mut().zip(outputs) {
            let a = self.cfg.curve.actuator(f64::from(x));
            if a <= margin || a >= 1.0 - margin {
                return Err(Reject::Saturated);
            }
            *share = self.cfg.curve.thrust_fraction(f64::from(x));
        }
        let fast = s.axes.iter().any(|a| a.gyro.abs() > self.cfg.max_body_rate);
        if fast || (f - G0).abs() > self.cfg.max_accel_dev {
            return Err(Reject::Aggressive);
        }
        if t < self.holdoff_until {
            return Err(Reject::SegmentStart);
        }
        Ok(GatedVertical {
            specific_force: f,
            shares,
            motor_count: outputs.len(),
            per_motor: v.source == ThrustSource::Motors && outputs.len() >= 2,
            voltage_v: v
                .voltage_v
                .map(f64::from)
                .filter(|v| v.is_finite() && *v > 0.0),
            climb_m_s: v.climb_m_s.map(f64::from).filter(|c| c.is_finite()),
            lateral: [s.axes[0].accel, s.axes[1].accel],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sample::{AxisSample, VerticalSample};

    fn sample(t: f64, f: f64, x: f32, gyro: f64) -> FlightSample {
        let axis = AxisSample {
            gyro,
            accel: 0.0,
            reference: 0.0,
        };
        FlightSample {
            t_s: t,
            sensor_s: t,
            period_s: 0.01,
            axes: [axis, axis],
            new_segment: false,
            fill: None,
            vertical: Some(VerticalSample {
                specific_force: f,
                motors: [x; MAX_MOTORS],
                motor_count: 4,
                source: ThrustSource::Motors,
                voltage_v: Some(16.0),
                current_a: None,
                climb_m_s: None,
            }),
        }
    }

    #[test]
    fn each_reason_is_counted() {
        // GIVEN a gate with a 1 s hold-off
        let cfg = ThrustConfig {
            holdoff_s: 1.0,
            ..ThrustConfig::default()
        };
        let mut g = ThrustGate::new(cfg);
        // WHEN fed a sample of each kind
        assert_eq!(
            g.check(&sample(0.0, G0, 0.5, 0.0)),
            Err(Reject::SegmentStart)
        );
        assert!(g.check(&sample(1.5, G0, 0.5, 0.0)).is_ok());
        assert_eq!(g.check(&sample(1.5, G0, 0.5, 0.0)), Err(Reject::Clock));
        assert_eq!(
            g.check(&sample(1.6, f64::NAN, 0.5, 0.0)),
            Err(Reject::NonFinite)
        );
        assert_eq!(g.check(&sample(1.7, G0, 0.99, 0.0)), Err(Reject::Saturated));
        assert_eq!(g.check(&sample(1.8, G0, 0.1, 0.0)), Err(Reject::Saturated));
        assert_eq!(g.check(&sample(1.9, G0, 0.5, 3.0)), Err(Reject::Aggressive));
        assert_eq!(
            g.check(&sample(2.0, 2.0 * G0, 0.5, 0.0)),
            Err(Reject::Aggressive)
        );
        let mut none = sample(2.1, G0, 0.5, 0.0);
        none.vertical = None;
        assert_eq!(g.check(&none), Err(Reject::NoVertical));
        assert_eq!(
            g.check(&sample(f64::INFINITY, G0, 0.5, 0.0)),
            Err(Reject::NonFinite)
        );
        // THEN every reason has its count
        let c = g.counts();
        assert_eq!(
            (c.accepted, c.segment_start, c.clock, c.non_finite),
            (1, 1, 1, 2)
        );
        assert_eq!((c.saturated, c.aggressive, c.no_vertical), (2, 2, 1));
    }

    #[test]
    fn a_new_segment_holds_off_again() {
        let mut g = ThrustGate::new(ThrustConfig::default());
        assert!(g.check(&sample(0.0, G0, 0.5, 0.0)).is_err());
        assert!(g.check(&sample(5.0, G0, 0.5, 0.0)).is_ok());
        let mut s = sample(6.0, G0, 0.5, 0.0);
        s.new_segment = true;
        assert_eq!(g.check(&s), Err(Reject::SegmentStart));
        assert!(g.check(&sample(9.5, G0, 0.5, 0.0)).is_ok());
    }
}
