//! Gating: which IMU samples reach the estimators, as a pure state machine.
//!
//! On the ground (disarmed, or landed) the IMU biases are estimated, as in
//! the paper; in flight, samples pass with the biases removed and the
//! latest pilot reference held onto the IMU's grid. Non-finite or saturated
//! values, time going backwards and duplicates are rejected with a counter
//! per reason; a gap longer than a few sample periods starts a new segment,
//! which the estimators never bridge. The sample rate is measured, never
//! assumed: the median of recent intervals finds it (robust to a gap or a
//! late sample), the mean of the intervals near it since the rate was set
//! is the period (a clock of 1 ms steps at 48.5 Hz logs 19 to 22 ms,
//! whose median flips between 20 and 21 ms while their mean converges on
//! 20.6), and a new rate is set only when the median leaves the period by
//! more than [`RATE_HYSTERESIS`]: a real new rate
//! (another stream interval) moves it by far more, and each move rebuilds
//! the estimators (a new segment), which a jittery clock must not cause.

use crate::sample::{AxisSample, Fill};
use serde::Serialize;

/// How far the median interval must leave the period for a new rate, as a
/// fraction: above the jitter of a 1 ms clock at 50 Hz (20 against 21 ms,
/// 5 %), below any change of stream interval (a factor).
pub const RATE_HYSTERESIS: f64 = 0.1;

/// One IMU sample in SI units on FRD body axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    /// The sensor's own time, us.
    pub t_us: u64,
    /// Body rates (x, y, z), rad/s.
    pub gyro: [f64; 3],
    /// Specific force (x, y, z), m/s^2.
    pub accel: [f64; 3],
    /// A raw value sat at its integer limit.
    pub saturated: bool,
}

/// Gate settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GateConfig {
    /// A gap longer than this many sample periods starts a new segment.
    pub gap_periods: f64,
    /// Time going back by more than this is a sensor restart, not a glitch, s.
    pub restart_s: f64,
    /// Ground samples needed before biases are used.
    pub bias_min_samples: u64,
    /// Intervals in the rate estimate.
    pub rate_window: usize,
}

/// Samples rejected, per reason.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Rejects {
    /// NaN or infinite values.
    pub nan: u64,
    /// Saturated raw values.
    pub saturated: u64,
    /// Time going backwards.
    pub backwards: u64,
    /// Same time as the previous sample.
    pub duplicate: u64,
    /// Gaps that split the data (samples after them are used).
    pub gap: u64,
    /// Samples filled by interpolation across short holes.
    pub filled: u64,
    /// On the ground (used for the biases instead).
    pub ground: u64,
    /// In flight before any pilot reference arrived.
    pub no_reference: u64,
    /// The sensor's clock went back by more than `restart_s` (a reboot or a
    /// wrap): a new segment starts (the sample is used).
    pub clock_restart: u64,
}

/// What the gate did with a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gated {
    /// A flight sample: roll and pitch axes. `new_segment` when the data
    /// before it must not be bridged.
    Sample {
        /// Roll (gyro x, -accel y) and pitch (gyro y, +accel x) axes.
        axes: [AxisSample; 2],
        /// The data before this sample is another segment.
        new_segment: bool,
        /// Samples missing just before this one, to interpolate.
        fill: Option<Fill>,
    },
    /// Not used (see [`Rejects`]).
    Rejected,
}

/// The gate's state.
#[derive(Debug, Clone, PartialEq)]
pub struct Gate {
    cfg: GateConfig,
    armed: bool,
    landed: Option<bool>,
    last_t_us: Option<u64>,
    intervals: Vec<f64>,
    /// The same intervals sorted (kept so by insertion: the median is read,
    /// not sorted for, on every sample a jittery clock gives).
    sorted: Vec<f64>,
    next_interval: usize,
    /// The median of `intervals`, refreshed as they change (not per call:
    /// three calls a sample made sorting the window a third of replay's time).
    period: Option<f64>,
    /// Intervals within a quarter of the period since the rate was last
    /// set, and their sum: the period is their mean.
    near_n: u64,
    near_sum: f64,
    bias_n: u64,
    bias_sum: [f64; 4],
    bias: [f64; 4],
    reference: Option<(f64, f64)>,
    pending_segment: bool,
    last_flight: Option<(u64, [AxisSample; 2])>,
    /// Rejections per reason.
    pub rejects: Rejects,
    /// Samples passed on.
    pub used: u64,
}

impl Gate {
    /// A gate on the ground.
    pub fn new(cfg: GateConfig) -> Self {
        Self {
            cfg,
            armed: false,
            landed: None,
            last_t_us: None,
            intervals: Vec::with_capacity(cfg.rate_window),
            sorted: Vec::with_capacity(cfg.rate_window),
            next_interval: 0,
            period: None,
            near_n: 0,
            near_sum: 0.0,
            bias_n: 0,
            bias_sum: [0.0; 4],
            bias: [0.0; 4],
            reference: None,
            pending_segment: true,
            last_flight: None,
            rejects: Rejects::default(),
            used: 0,
        }
    }

    /// The autopilot's armed state. Arming freezes the ground biases.
    pub fn set_armed(&mut self, armed: bool) {
        if armed && !self.armed && self.bias_n >= self.cfg.bias_min_samples {
            self.bias = self.bias_sum.map(|s| s / self.bias_n as f64);
        }
        if !armed && self.armed {
            self.bias_n = 0;
            self.bias_sum = [0.0; 4];
            self.pending_segment = true;
        }
        self.armed = armed;
    }

    /// The autopilot's landed state, where it sends one.
    pub fn set_landed(&mut self, landed: bool) {
        if self.landed == Some(false) && landed {
            self.pending_segment = true;
        }
        self.landed = Some(landed);
    }

    /// The latest pilot reference (roll, pitch).
    pub fn set_reference(&mut self, roll: f64, pitch: f64) {
        if roll.is_finite() && pitch.is_finite() {
            self.reference = Some((roll, pitch));
        }
    }

    /// The exogenous signal changed (a flight mode under `auto`): the
    /// last reference is another signal's, so it is dropped and the next
    /// sample starts a segment; no estimate mixes two references.
    pub fn switch_reference(&mut self) {
        self.reference = None;
        self.pending_segment = true;
    }

    /// In flight: armed and not reported landed.
    pub fn in_flight(&self) -> bool {
        self.armed && self.landed != Some(true)
    }

    /// The measured sample period, s (median of recent intervals).
    pub fn period_s(&self) -> Option<f64> {
        self.period
    }

    /// The period: the mean of the intervals within a quarter of their
    /// median (the jitter of a coarse clock averaged, an outlier not).
    fn measured_period(&self) -> Option<f64> {
        let m = self.median_interval()?;
        let near = self
            .intervals
            .iter()
            .filter(|&&d| (d - m).abs() <= 0.25 * m);
        let (n, sum) = near.fold((0usize, 0.0), |(n, s), d| (n + 1, s + d));
        let mean = if n > 0 { sum / n as f64 } else { m };
        // a uniform clock keeps its median exactly (not a mean one ulp off)
        Some(if (mean - m).abs() <= 1e-9 * m {
            m
        } else {
            mean
        })
    }

    fn median_interval(&self) -> Option<f64> {
        if self.intervals.len() < self.cfg.rate_window.min(8) {
            return None;
        }
        Some(self.sorted[self.sorted.len() / 2])
    }

    /// Gates one sample. Inlined into its caller, so that the gated
    /// sample's fields stay in registers (returned through memory, each
    /// was stored and read straight back: a stall per field on every
    /// sample).
    #[inline]
    pub fn push(&mut self, s: &ImuSample) -> Gated {
        if !s.gyro.iter().chain(&s.accel).all(|v| v.is_finite()) {
            self.rejects.nan += 1;
            return Gated::Rejected;
        }
        if s.saturated {
            self.rejects.saturated += 1;
            return Gated::Rejected;
        }
        if let Some(last) = self.last_t_us {
            if s.t_us == last {
                self.rejects.duplicate += 1;
                return Gated::Rejected;
            }
            if s.t_us < last {
                if (last - s.t_us) as f64 * 1e-6 < self.cfg.restart_s {
                    self.rejects.backwards += 1;
                    return Gated::Rejected;
                }
                // the sensor's clock restarted (reboot, wrap): a new segment
                self.rejects.clock_restart += 1;
                self.pending_segment = true;
            } else {
                let dt = (s.t_us - last) as f64 * 1e-6;
                match self.period_s() {
                    Some(p) if dt > self.cfg.gap_periods * p => {
                        self.rejects.gap += 1;
                        self.pending_segment = true;
                    }
                    _ => self.record_interval(dt),
                }
            }
        }
        self.last_t_us = Some(s.t_us);
        if !self.in_flight() {
            self.rejects.ground += 1;
            if !self.armed {
                self.bias_n += 1;
                let b = [s.gyro[0], s.gyro[1], s.accel[0], s.accel[1]];
                for (sum, v) in self.bias_sum.iter_mut().zip(b) {
                    *sum += v;
                }
            }
            return Gated::Rejected;
        }
        let Some((roll_ref, pitch_ref)) = self.reference else {
            self.rejects.no_reference += 1;
            return Gated::Rejected;
        };
        self.used += 1;
        let b = self.bias;
        let mut new_segment = std::mem::take(&mut self.pending_segment);
        // a hole since the last flight sample longer than gap_periods (its
        // samples rejected: on the ground, without reference, not finite)
        // is a new segment, never interpolated across
        if let (Some((t_prev, _)), Some(p)) = (self.last_flight, self.period_s()) {
            if !new_segment
                && (s.t_us.saturating_sub(t_prev)) as f64 * 1e-6 > self.cfg.gap_periods * p
            {
                self.rejects.gap += 1;
                new_segment = true;
            }
        }
        let axes = [
            AxisSample {
                gyro: s.gyro[0] - b[0],
                accel: -(s.accel[1] - b[3]),
                reference: roll_ref,
            },
            AxisSample {
                gyro: s.gyro[1] - b[1],
                accel: s.accel[0] - b[2],
                reference: pitch_ref,
            },
        ];
        let fill = match (self.last_flight, self.period_s()) {
            (Some((t_prev, from)), Some(p)) if !new_segment && s.t_us > t_prev => {
                let steps = ((s.t_us - t_prev) as f64 * 1e-6 / p).round() as u32;
                (steps >= 2).then(|| Fill {
                    from,
                    missing: steps - 1,
                })
            }
            _ => None,
        };
        if let Some(f) = fill {
            self.rejects.filled += u64::from(f.missing);
        }
        self.last_flight = Some((s.t_us, axes));
        Gated::Sample {
            axes,
            new_segment,
            fill,
        }
    }

    fn insert_sorted(&mut self, dt: f64) {
        let at = self.sorted.partition_point(|v| v.total_cmp(&dt).is_lt());
        self.sorted.insert(at, dt);
    }

    fn record_interval(&mut self, dt: f64) {
        let known = self.period;
        if self.intervals.len() < self.cfg.rate_window {
            self.intervals.push(dt);
            self.insert_sorted(dt);
        } else {
            let old = std::mem::replace(&mut self.intervals[self.next_interval], dt);
            // the same interval out as in (every sample of a uniform
            // clock): the sorted window is unchanged, so it is not shifted
            // out and back (two moves of the window a sample)
            if old.to_bits() != dt.to_bits() {
                if let Ok(i) = self.sorted.binary_search_by(|v| v.total_cmp(&old)) {
                    self.sorted.remove(i);
                }
                self.insert_sorted(dt);
            }
            self.next_interval = (self.next_interval + 1) % self.cfg.rate_window;
        }
        // the median moves only when an interval off it enters the window
        if known.is_none_or(|p| (dt - p).abs() > 1e-9 * p)
            || self.intervals.len() < self.cfg.rate_window
        {
            let moved = match (known, self.median_interval()) {
                (Some(p), Some(m)) => (m - p).abs() > RATE_HYSTERESIS * p,
                _ => true,
            };
            if moved || self.intervals.len() < self.cfg.rate_window {
                self.period = self.measured_period();
                self.near_n = 0;
                self.near_sum = 0.0;
                return;
            }
        }
        // a steady rate: the mean of every interval near it since it was
        // set (a uniform clock keeps its median exactly)
        if let (Some(p), Some(m)) = (self.period, self.median_interval()) {
            if (dt - p).abs() <= 0.25 * p {
                self.near_n += 1;
                self.near_sum += dt;
                let mean = self.near_sum / self.near_n as f64;
                self.period = Some(if (mean - m).abs() <= 1e-9 * m {
                    m
                } else {
                    mean
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn imu(t_us: u64, gx: f64) -> ImuSample {
        ImuSample {
            t_us,
            gyro: [gx, 0.0, 0.0],
            accel: [0.1, 0.2, -9.81],
            saturated: false,
        }
    }

    /// GIVEN a clock that is uniform for stretches, with jitter and a
    /// changed interval between them WHEN samples pass THEN the sorted
    /// window is always the window sorted (an interval replaced by its
    /// equal leaves it as it is).
    #[test]
    fn the_sorted_window_is_the_window_sorted() {
        let mut g = Gate::new(crate::settings::reader(&crate::settings::defaults()).gate);
        let mut t = 0;
        for k in 0..400u64 {
            t += match k {
                0..=99 => 5000,
                100..=199 => 5000 + (k % 3) * 1000,
                200..=299 => 10_000,
                _ => 5000,
            };
            g.push(&imu(t, 0.01));
            let mut want = g.intervals.clone();
            want.sort_by(f64::total_cmp);
            assert_eq!(g.sorted, want, "sample {k}");
        }
        assert_eq!(g.period_s(), Some(0.005));
    }

    #[test]
    fn ground_then_flight_removes_biases_and_measures_the_rate() {
        let mut g = Gate::new(crate::settings::reader(&crate::settings::defaults()).gate);
        for k in 0..100 {
            assert_eq!(g.push(&imu(k * 5000, 0.01)), Gated::Rejected);
        }
        assert_eq!(g.rejects.ground, 100);
        assert!((g.period_s().unwrap() - 0.005).abs() < 1e-12);
        g.set_armed(true);
        assert_eq!(g.push(&imu(100 * 5000, 0.01)), Gated::Rejected);
        assert_eq!(g.rejects.no_reference, 1);
        g.set_reference(0.2, -0.1);
        let Gated::Sample {
            axes, new_segment, ..
        } = g.push(&imu(101 * 5000, 0.51))
        else {
            panic!()
        };
        assert!(new_segment, "first flight sample starts a segment");
        assert!((axes[0].gyro - 0.5).abs() < 1e-12);
        assert!(
            axes[0].accel.abs() < 1e-12 && axes[1].accel.abs() < 1e-12,
            "lateral biases removed"
        );
        assert_eq!((axes[0].reference, axes[1].reference), (0.2, -0.1));
        let Gated::Sample { new_segment, .. } = g.push(&imu(102 * 5000, 0.0)) else {
            panic!()
        };
        assert!(!new_segment);
    }

    /// Found by the onboard_log fuzz target: 4 KB of DataFlash whose
    /// landed state flickered made 283 million interpolated samples.
    #[test]
    fn a_stretch_on_the_ground_mid_flight_is_a_new_segment_not_a_fill() {
        let mut g = Gate::new(crate::settings::reader(&crate::settings::defaults()).gate);
        for k in 0..100 {
            g.push(&imu(k * 5000, 0.0));
        }
        g.set_armed(true);
        g.set_reference(0.0, 0.0);
        for k in 100..200 {
            assert!(matches!(g.push(&imu(k * 5000, 0.0)), Gated::Sample { .. }));
        }
        // landed for 10 s, every sample rejected, then flying again
        g.set_landed(true);
        for k in 200..2200 {
            assert_eq!(g.push(&imu(k * 5000, 0.0)), Gated::Rejected);
        }
        g.set_landed(false);
        let Gated::Sample {
            new_segment, fill, ..
        } = g.push(&imu(2200 * 5000, 0.0))
        else {
            panic!()
        };
        assert!(new_segment && fill.is_none());
        // 10 s of samples that are not finite, in flight
        for k in 2201..4201 {
            assert_eq!(g.push(&imu(k * 5000, f64::NAN)), Gated::Rejected);
        }
        let Gated::Sample {
            new_segment, fill, ..
        } = g.push(&imu(4201 * 5000, 0.0))
        else {
            panic!()
        };
        assert!(new_segment && fill.is_none());
        assert_eq!(g.rejects.filled, 0);
    }

    /// GIVEN a 1 ms clock at 49 Hz (intervals of 20 and 21 ms, the
    /// median flipping between them) WHEN gated THEN the period stays
    /// within 1 % (the driver's rebuild tolerance) and converges on their
    /// mean; a stream at twice the rate moves it at once.
    #[test]
    fn a_jittery_clock_keeps_its_period_a_new_rate_moves_it() {
        let mut g = Gate::new(crate::settings::reader(&crate::settings::defaults()).gate);
        let mut t = 0u64;
        let mut seen = Vec::new();
        let mut medians = std::collections::BTreeSet::new();
        let mut x = 12345u64;
        for k in 0..2000u64 {
            // 20 or 21 ms at random (a linear congruential bit), so that
            // the window's median flips between the two
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            t += if x >> 63 == 0 { 20_000 } else { 21_000 };
            g.push(&imu(t, 0.0));
            if k > 100 {
                seen.push(g.period_s().unwrap());
                medians.insert((g.median_interval().unwrap() * 1e6).round() as u64);
            }
        }
        assert_eq!(medians.len(), 2, "the median never flipped: {medians:?}");
        // within the driver's 1 % all along (no rebuild), converging on 20.5 ms
        let (lo, hi) = seen
            .iter()
            .fold((f64::MAX, 0.0f64), |(l, h), &p| (l.min(p), h.max(p)));
        assert!(hi / lo < 1.01, "the period moved from {lo} to {hi}");
        let last = *seen.last().unwrap();
        assert!((last - 0.0205).abs() < 0.0001, "{last}");
        for _ in 0..40 {
            t += 10_000;
            g.push(&imu(t, 0.0));
        }
        assert!((g.period_s().unwrap() - 0.01).abs() < 1e-9);
    }

    #[test]
    fn a_short_hole_is_filled_a_long_one_splits() {
        let mut g = Gate::new(crate::settings::reader(&crate::settings::defaults()).gate);
        g.set_armed(true);
        g.set_reference(0.0, 0.0);
        for k in 0..40 {
            g.push(&imu(k * 5000, 0.0));
        }
        let Gated::Sample {
            fill, new_segment, ..
        } = g.push(&imu(42 * 5000, 1.0))
        else {
            panic!()
        };
        assert_eq!(fill.map(|f| f.missing), Some(2));
        assert!(!new_segment);
        assert_eq!(g.rejects.filled, 2);
        let Gated::Sample {
            fill, new_segment, ..
        } = g.push(&imu(60 * 5000, 1.0))
        else {
            panic!()
        };
        assert!(
            fill.is_none() && new_segment,
            "18 periods is a gap, not a hole"
        );
    }

    #[test]
    fn bad_samples_are_rejected_by_reason_and_gaps_split() {
        let mut g = Gate::new(crate::settings::reader(&crate::settings::defaults()).gate);
        g.set_armed(true);
        g.set_reference(0.0, 0.0);
        for k in 0..40 {
            g.push(&imu(k * 5000, 0.0));
        }
        let mut nan = imu(40 * 5000, f64::NAN);
        assert_eq!(g.push(&nan), Gated::Rejected);
        nan.gyro[0] = 0.0;
        nan.saturated = true;
        assert_eq!(g.push(&nan), Gated::Rejected);
        assert_eq!(g.push(&imu(39 * 5000, 0.0)), Gated::Rejected);
        assert_eq!(g.push(&imu(38 * 5000, 0.0)), Gated::Rejected);
        let Gated::Sample { new_segment, .. } = g.push(&imu(5_000_000, 0.0)) else {
            panic!()
        };
        assert!(new_segment, "a 4.8 s gap splits");
        assert_eq!(
            (
                g.rejects.nan,
                g.rejects.saturated,
                g.rejects.duplicate,
                g.rejects.backwards,
                g.rejects.gap
            ),
            (1, 1, 1, 1, 1)
        );
        let Gated::Sample { new_segment, .. } = g.push(&imu(1000, 0.0)) else {
            panic!()
        };
        assert!(new_segment, "a clock restart splits too");
    }
}
