//! The change test: did the level of a block series (`y`, or one motor's
//! share) step within the last few blocks?
//!
//! For a candidate change time `j`, `n_a = N - j` blocks after it (from
//! `min_after` to `window_blocks`) and up to `ref_blocks` before it (at
//! least `min_before`, all of the same regime), the two-sample statistic
//! of a mean shift at known AR(1) noise ([`super::noise`]) is
//!
//! ```text
//! d_j = mean(after) - mean(before),   V_j = V(n_a) + V(n_b),   T_j = d_j^2 / V_j
//! ```
//!
//! (the two means' covariance, positive for `rho > 0`, is left out, which
//! errs wide), and the scan takes the largest `T_j`. With a smallest
//! change worth deciding `delta0` (the model's own error on climbs is a
//! few %, and a payload worth a warning is more), the null is
//! `|shift| <= delta0` and the statistic its GLR at the boundary,
//!
//! ```text
//! T_j = max(|d_j| - delta0, 0)^2 / V_j
//! ```
//!
//! (`delta0 = 0`: the plain test). It is tested at every
//! block with `W = window_blocks - min_after + 1` candidates (and `k`
//! series: the motors), so `3600 / block_s * W * k` tests an hour. The
//! threshold is Bonferroni's over them: with `q = rate / (tests per hour)`,
//!
//! ```text
//! T* = z^2,   z = Phi^-1(1 - q / 2)
//! ```
//!
//! which errs safe, since neighbouring candidates and consecutive scans
//! share their blocks (the rate measured on Gaussian blocks is in the
//! tests).

use super::config::ThrustConfig;
use super::noise::BlockNoise;
use crate::estimate::fuse::Gaussian;
use crate::signal::normal::normal_quantile;

/// Which candidates are scanned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShiftScan {
    /// Candidates within this many blocks of the end.
    pub window_blocks: usize,
    /// Blocks after a candidate, at least.
    pub min_after: usize,
    /// Blocks before a candidate, at least.
    pub min_before: usize,
    /// Blocks before a candidate, at most.
    pub ref_blocks: usize,
    /// The smallest shift worth deciding, `delta0` (module docs).
    pub min_change: f64,
}

impl ShiftScan {
    /// The scan of the settings `cfg`.
    pub fn of(cfg: &ThrustConfig) -> Self {
        Self {
            window_blocks: cfg.window_blocks,
            min_after: cfg.min_after,
            min_before: cfg.min_before,
            ref_blocks: cfg.ref_blocks,
            min_change: cfg.min_change,
        }
    }

    /// The scan of `cfg` without a smallest change.
    pub fn plain(cfg: &ThrustConfig) -> Self {
        Self {
            min_change: 0.0,
            ..Self::of(cfg)
        }
    }

    /// The motors' test: the scan of `cfg` with the motors' smallest
    /// change worth deciding (`min_imbalance_change`).
    pub fn motors(cfg: &ThrustConfig) -> Self {
        Self {
            min_change: cfg.min_imbalance_change,
            ..Self::of(cfg)
        }
    }

    /// Candidate change times per scan.
    pub fn candidates(&self) -> usize {
        self.window_blocks.saturating_sub(self.min_after) + 1
    }

    /// The statistic's threshold for `per_hour` false alarms per flight
    /// hour over `series` series scanned together (module docs).
    pub fn threshold(&self, per_hour: f64, block_s: f64, series: usize) -> f64 {
        let tests = 3600.0 / block_s * (self.candidates() * series.max(1)) as f64;
        let q = (per_hour / tests).clamp(1e-300, 1.0);
        let z = normal_quantile(1.0 - 0.5 * q);
        z * z
    }

    /// The most likely shift at the end of `y` (the current regime's
    /// latest blocks, oldest first); None when too few blocks.
    pub fn scan(&self, y: &[f64], noise: &BlockNoise) -> Option<Shift> {
        self.scan_with(y, |a, b| noise.var_of_mean(a) + noise.var_of_mean(b))
    }

    /// [`Self::scan`] with the variance of the contrast of `a` blocks
    /// after against `b` before given by `var(a, b)`.
    pub fn scan_with(&self, y: &[f64], var: impl Fn(usize, usize) -> f64) -> Option<Shift> {
        let n = y.len();
        let mut prefix = Vec::with_capacity(n + 1);
        prefix.push(0.0);
        let mut acc = 0.0;
        for v in y {
            acc += v;
            prefix.push(acc);
        }
        let mut best: Option<Shift> = None;
        for after in self.min_after..=self.window_blocks.min(n) {
            let j = n - after;
            let before = j.min(self.ref_blocks);
            if before < self.min_before {
                continue;
            }
            let ma = (prefix[n] - prefix[j]) / after as f64;
            let mb = (prefix[j] - prefix[j - before]) / before as f64;
            let var = var(after, before);
            let d = ma - mb;
            let excess = (d.abs() - self.min_change).max(0.0);
            let stat = excess * excess / var;
            if stat.is_finite() && best.as_ref().is_none_or(|b| stat > b.stat) {
                best = Some(Shift {
                    after,
                    before,
                    delta: Gaussian::new(d, var),
                    stat,
                });
            }
        }
        best
    }
}

/// Where inside a decided shift's after part the step is: the scan
/// decides on at least `min_after` blocks after the change, so right after
/// a step its after part may still hold blocks of the old level. Among the
/// splits `a = 1..=after` the one with the smallest residual sum of squares
/// of a two-level fit (the largest `(m_a - m_b)^2 a b / (a + b)`) places
/// the step; it is sized there, with the variance `var(a, b)`. The
/// decision's statistic is kept.
pub fn relocate(
    y: &[f64],
    decided: Shift,
    ref_blocks: usize,
    var: impl Fn(usize, usize) -> f64,
) -> Shift {
    let n = y.len();
    let mean = |lo: usize, hi: usize| y[lo..hi].iter().sum::<f64>() / (hi - lo) as f64;
    let mut best = decided;
    let mut best_fit = f64::NEG_INFINITY;
    for a in 1..=decided.after.min(n.saturating_sub(1)) {
        let j = n - a;
        let b = j.min(ref_blocks.max(1));
        let d = mean(j, n) - mean(j - b, j);
        let fit = d * d * (a * b) as f64 / (a + b) as f64;
        if fit.is_finite() && fit > best_fit {
            best_fit = fit;
            best = Shift {
                after: a,
                before: b,
                delta: Gaussian::new(d, var(a, b)),
                stat: decided.stat,
            };
        }
    }
    best
}

/// The most likely shift of a scan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shift {
    /// Blocks after the change time (the change is `after` blocks from the end).
    pub after: usize,
    /// Reference blocks before it.
    pub before: usize,
    /// Level after minus level before, with its variance.
    pub delta: Gaussian,
    /// `T = d^2 / V`.
    pub stat: f64,
}

/// False alarms per hour of the scan on Gaussian AR(1) blocks of known
/// noise, restarting the reference after each alarm as the tracker does;
/// deterministic per seed.
pub fn null_alarm_rate(
    scan: &ShiftScan,
    rho: f64,
    threshold: f64,
    block_s: f64,
    hours: f64,
    seed: u64,
) -> f64 {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let noise = BlockNoise { sd: 1.0, rho };
    let w = (1.0 - rho * rho).sqrt();
    let keep = scan.ref_blocks + scan.window_blocks;
    let steps = (hours * 3600.0 / block_s).round() as usize;
    let (mut y, mut e, mut alarms) = (Vec::with_capacity(keep + 1), 0.0, 0usize);
    for _ in 0..steps {
        let z: f64 = StandardNormal.sample(&mut rng);
        e = rho * e + w * z;
        y.push(e);
        if y.len() > keep {
            y.remove(0);
        }
        if let Some(s) = scan.scan(&y, &noise)
            && s.stat > threshold
        {
            alarms += 1;
            y.drain(..y.len() - s.after);
        }
    }
    alarms as f64 / hours
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimate::thrust::config::ThrustConfig;

    fn scan() -> ShiftScan {
        ShiftScan::plain(&ThrustConfig::default())
    }

    #[test]
    fn a_step_is_located_and_sized() {
        // GIVEN 30 blocks at 0, then 3 at 0.1, noise-free but a stated sd 0.01
        let mut y = vec![0.0; 30];
        y.extend([0.1; 3]);
        let noise = BlockNoise { sd: 0.01, rho: 0.0 };
        let s = scan().scan(&y, &noise).unwrap();
        // THEN the change is 3 blocks from the end, of 0.1
        assert_eq!(s.after, 3);
        assert!((s.delta.mean - 0.1).abs() < 1e-12);
        assert!((s.delta.var - 0.0001 * (1.0 / 3.0 + 1.0 / 30.0)).abs() < 1e-12);
        assert!(s.stat > scan().threshold(0.01, 0.5, 1));
        // and too few blocks give no scan
        assert_eq!(scan().scan(&y[..11], &noise), None);
    }

    #[test]
    fn the_threshold_grows_with_the_tests() {
        let s = scan();
        let one = s.threshold(0.01, 0.5, 1);
        assert!(one > 20.0 && one < 35.0, "{one}");
        assert!(s.threshold(0.01, 0.5, 8) > one);
        assert!(s.threshold(0.01, 0.1, 1) > one);
    }

    #[test]
    fn the_null_rate_is_below_the_stated_one() {
        // GIVEN a threshold for 20 alarms an hour (to be measurable), AR(1) 0.5
        let s = scan();
        let stated = 20.0;
        let t = s.threshold(stated, 0.5, 1);
        // WHEN 50 hours of unchanged blocks are scanned
        let rate = null_alarm_rate(&s, 0.5, t, 0.5, 50.0, 11);
        // THEN alarms come no faster than stated (Bonferroni errs safe) but
        // not absurdly slower
        assert!(rate <= stated, "{rate}");
        assert!(rate > 0.5, "{rate}");
    }
}
