//! The noise scale `kappa` of the segment estimator: the segment's
//! measured variance of the ratio over its white-noise variance,
//!
//! ```text
//! kappa = max(var_sandwich, var_empirical) / var_white,
//! ```
//!
//! learned per axis from the segment's own blocks, with the rules that keep
//! a change out of it ([`NoiseScale::learn`]).
//!
//! The segment tracker keeps two of them, which differ only in how many
//! blocks the first scale is measured on: the estimates' (20, as soon as
//! there is a segment to measure) and the change scan's (the segment age of
//! the last instrument refit, 40 by default). A scale measured on 20 blocks
//! is a noisy one: over 300 paper-scenario flights `kappa` had the
//! quantiles 0.24 (1 %), 0.27 (5 %), 0.58 (median) at 20 blocks and 0.33,
//! 0.40, 0.67 at 40 (`change_trace --kind 0 --kappas 300`). A first scale
//! from that low tail makes every later scan look unclean, so no larger
//! scale comes due (the lock of [`super::change`]'s module docs): the paper
//! scenario's payload warnings on unchanged flights were at scales of 0.17
//! to 0.32, decided 29 to 43 s after take-off. Until the scan's own first
//! scale is in, the scan tests with the estimates' scale as a *measured*
//! variance, its statistic mapped through the Student tail of the blocks
//! the scale rests on ([`super::change::known_scale_stat`]); after it, with
//! the scan's scale as a known one. Both scales carry over flights, so
//! only the first 40 s after start-up pay the Student tail.
//!
//! The scale depends on the vehicle's ratio `a = lambda / m`: on unchanged
//! 90 s paper-scenario flights (120 per mass, the scale measured on 84
//! blocks) it was 0.78, 0.67, 0.54 and 0.47 at `a` = 0.90, 0.79, 0.62 and
//! 0.51 (0.40, 0.455, 0.582 and 0.70 kg), about `kappa ~ a^0.92`. A scale
//! carried over a change in the mass ([`NoiseScale::carry_over`], a split)
//! is therefore carried in proportion to the ratio,
//!
//! ```text
//! kappa(a) = kappa_0 a / a_0,
//! ```
//!
//! `a_0` the segment's ratio where `kappa_0` was measured, until the new
//! segment's own scale comes due ([`NoiseScale::latest_at`]). Without it the
//! post-change segment of a +127 g pick-up stated too wide an sd: the rms
//! of error / stated sd was 0.81 to 0.90 at 10 to 20 blocks (0.86 to 0.98
//! with it; docs/results.md, "LAND NOW after a pick-up: the noise scale
//! carried in proportion to the ratio").

use std::collections::VecDeque;

/// A measured scale `kappa` and the segment's ratio `a` it was measured at.
pub type Measured = (f64, f64);

/// One noise scale per axis, with the scales waiting to come due.
#[derive(Debug, Clone)]
pub struct NoiseScale {
    /// Blocks the first scale of a flight is measured on, at least.
    first_blocks: usize,
    /// Blocks every later scale is measured on, at least.
    min_blocks: usize,
    /// Clean scans a measured scale waits for before it is used.
    delay: usize,
    kappa: Vec<Option<Measured>>,
    /// Per axis: the scale in use was measured before the last split.
    carried: Vec<bool>,
    /// Scales measured on clean scans, waiting for `delay` more.
    pending: VecDeque<Vec<Option<Measured>>>,
    /// The last `delay` scales that came due.
    recent: VecDeque<Vec<Option<Measured>>>,
}

impl NoiseScale {
    /// No scale yet on any of `axes` axes.
    pub fn new(axes: usize, first_blocks: usize, min_blocks: usize, delay: usize) -> Self {
        Self {
            first_blocks: first_blocks.max(min_blocks),
            min_blocks,
            delay,
            kappa: vec![None; axes],
            carried: vec![false; axes],
            pending: VecDeque::new(),
            recent: VecDeque::new(),
        }
    }

    /// Learns from the segment's measured scales (`scales`, per axis) on a
    /// segment of `blocks` blocks. A change inside the segment inflates the
    /// measured scale, and the scan cannot see a change in its last blocks:
    /// so a scale is taken only `delay` blocks after it was measured, when
    /// every scan since then was `clean`. The first scale is taken at once:
    /// without it there is no scan to say "clean".
    pub fn learn(&mut self, scales: &[Option<Measured>], blocks: usize, clean: bool) {
        if !clean {
            self.pending.clear();
        }
        let measured: Vec<Option<Measured>> = scales
            .iter()
            .zip(&self.kappa)
            .map(|(s, k)| {
                let min = if k.is_some() {
                    self.min_blocks
                } else {
                    self.first_blocks
                };
                s.filter(|_| blocks >= min)
            })
            .collect();
        for ((k, c), m) in self.kappa.iter_mut().zip(&mut self.carried).zip(&measured) {
            if k.is_none() && m.is_some() {
                (*k, *c) = (*m, false);
            }
        }
        if clean {
            self.pending.push_back(measured);
        }
        if self.pending.len() > self.delay {
            let due = self.pending.pop_front().unwrap_or_default();
            for ((k, c), m) in self.kappa.iter_mut().zip(&mut self.carried).zip(&due) {
                if m.is_some() {
                    (*k, *c) = (*m, false);
                }
            }
            self.recent.push_back(due);
            if self.recent.len() > self.delay {
                self.recent.pop_front();
            }
        }
    }

    /// The scales waiting are dropped (a split, a new flight); the scale
    /// in use stays.
    pub fn drop_pending(&mut self) {
        self.pending.clear();
    }

    /// A split: the scales waiting are dropped, and the scales in use are
    /// carried over to the new segment (another mass) until it measures
    /// its own ([`Self::latest_at`]).
    pub fn carry_over(&mut self) {
        self.drop_pending();
        self.carried.iter_mut().for_each(|c| *c = true);
    }

    /// The latest scale of axis `i`.
    pub fn latest(&self, i: usize) -> Option<f64> {
        self.kappa.get(i).copied().flatten().map(|(k, _)| k)
    }

    /// The latest scale of axis `i` for a segment at ratio `a`: as measured
    /// on the current segment, or carried over a split in proportion to
    /// the ratio, `kappa_0 a / a_0` (module docs).
    pub fn latest_at(&self, i: usize, a: f64) -> Option<f64> {
        let (k, a0) = self.kappa.get(i).copied().flatten()?;
        let carry = self.carried.get(i).copied().unwrap_or(false);
        let proportional = carry && a.is_finite() && a > 0.0 && a0.is_finite() && a0 > 0.0;
        Some(if proportional { k * a / a0 } else { k })
    }

    /// The largest of the last scales that came due on axis `i` and the
    /// latest.
    pub fn largest_recent(&self, i: usize) -> Option<f64> {
        self.recent
            .iter()
            .filter_map(|m| m.get(i).copied().flatten().map(|(k, _)| k))
            .chain(self.latest(i))
            .reduce(f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// GIVEN a scale whose first value needs 40 blocks WHEN scales come on
    /// shorter segments THEN none is taken, and the one on 40 blocks is
    /// taken at once.
    #[test]
    fn the_first_scale_waits_for_its_blocks() {
        let mut s = NoiseScale::new(1, 40, 20, 3);
        for n in 20..40 {
            s.learn(&[Some((0.2, 0.8))], n, true);
            assert_eq!(s.latest(0), None, "at {n} blocks");
        }
        s.learn(&[Some((0.7, 0.8))], 40, true);
        assert_eq!(s.latest(0), Some(0.7));
        assert_eq!(s.largest_recent(0), Some(0.7));
    }

    /// GIVEN a first scale WHEN later scales are measured on clean scans
    /// THEN each comes due `delay` scans later, and an unclean scan drops
    /// the ones waiting.
    #[test]
    fn later_scales_come_due_after_clean_scans() {
        let mut s = NoiseScale::new(1, 20, 20, 2);
        s.learn(&[Some((1.0, 0.8))], 20, true);
        s.learn(&[Some((2.0, 0.8))], 21, true);
        s.learn(&[Some((3.0, 0.8))], 22, true);
        // the scale measured at 20 blocks came due
        assert_eq!(s.latest(0), Some(1.0));
        s.learn(&[Some((4.0, 0.8))], 23, false);
        s.learn(&[Some((5.0, 0.8))], 24, true);
        s.learn(&[Some((6.0, 0.8))], 25, true);
        assert_eq!(s.latest(0), Some(1.0), "2 and 3 were dropped");
        s.learn(&[Some((7.0, 0.8))], 26, true);
        assert_eq!(s.latest(0), Some(5.0));
        assert_eq!(s.largest_recent(0), Some(5.0));
        s.drop_pending();
        s.learn(&[Some((0.5, 0.8))], 27, true);
        assert_eq!(s.latest(0), Some(5.0));
        assert_eq!(s.largest_recent(0), Some(5.0));
    }

    /// GIVEN a scale of 0.6 measured at ratio 0.8 THEN at another ratio it
    /// is 0.6 on its own segment; WHEN carried over a split THEN it is
    /// `0.6 a / 0.8` until the new segment's own scale comes due.
    #[test]
    fn a_carried_scale_is_proportional_to_the_ratio() {
        let mut s = NoiseScale::new(1, 20, 20, 1);
        s.learn(&[Some((0.6, 0.8))], 20, true);
        assert_eq!(s.latest_at(0, 0.6), Some(0.6));
        s.carry_over();
        let k = s.latest_at(0, 0.6).unwrap();
        assert!((k - 0.45).abs() < 1e-12, "{k}");
        assert_eq!(s.latest(0), Some(0.6));
        s.learn(&[Some((0.5, 0.62))], 20, true);
        assert!(
            (s.latest_at(0, 0.6).unwrap() - 0.45).abs() < 1e-12,
            "not yet due"
        );
        s.learn(&[Some((0.55, 0.61))], 21, true);
        assert_eq!(s.latest_at(0, 0.6), Some(0.5));
    }
}
