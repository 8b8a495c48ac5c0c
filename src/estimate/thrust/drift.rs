//! The slow part of the level: what the relative track's sd must carry
//! beyond the blocks' AR(1), measured on the flight's own blocks.
//!
//! The AR(1) of [`super::noise`] is measured on consecutive differences,
//! so it sees the fast error only. On the real flights `y` has a slow
//! part besides (docs/thrust.md, "The track's stated sd"): a level that
//! wanders by 1 to 2 % within tens of seconds (gusts, the curve's error
//! following the command, the controller's slow modes), and on a vehicle
//! that logs no voltage a drift that keeps growing (the pack's sag is
//! not in the model: erle 218's semi-variogram reaches 2.6 % at 120 s,
//! 0.5 % at one block). Both are
//! modelled as a level `l(t)` beside the AR(1) error `e_b`,
//!
//! ```text
//! y_b  = l(t_b) + e_b,     l(t) = u(t) + r(t)
//! u:   stationary, variance sigma^2, uncorrelated beyond the short lag L1
//! r:   a random walk, Var(r(t) - r(t')) = q |t - t'|
//! ```
//!
//! so the semi-variogram of the learned blocks, the mean of
//! `d_L = y(t + L) - y(t)` squared (each pair under the same, current,
//! parameters), is
//!
//! ```text
//! E d_L^2 = 2 s^2 (1 - rho^(L / block_s)) + h(L),   h(L) = 2 sigma^2 + q L   (L >= L1)
//! ```
//!
//! measured at the two lags [`SHORT_LAG_S`] and [`LONG_LAG_S`]
//! (exponentially weighted over [`HORIZON`] pairs, from a prior worth
//! [`PRIOR_WEIGHT`] pairs, a pair beyond [`CLIP`] times the current rms
//! counted at the clip):
//!
//! ```text
//! q       = max(h(L2) - h(L1), 0) / (L2 - L1)
//! sigma^2 = max(h(L1) - q L1, 0) / 2
//! ```
//!
//! A block's variance against a reference regime `R` (blocks at times
//! `t_i`, `n` of them) then gains, with the random walk's `Cov(r(a),
//! r(b)) = q min(a, b)`,
//!
//! ```text
//! sigma^2 + q D,   D = t - 2 mean_i t_i + mean_ij min(t_i, t_j)
//! ```
//!
//! (`D` the variance of `r(t) - mean_R r` per unit `q`; [`Clock`] keeps the
//! two means as blocks are learned), and a level (the mean of the regime
//! `A`) against `R` gains `q (mean_AA min - 2 mean_AR min + mean_RR min)`
//! (`sigma^2` averages out over a regime of many blocks). Only the track
//! (`relative_mass`, `level_mass`) carries it: the change test has its own
//! measured contrasts ([`super::contrast`]).
//!
//! # A block the command stepped into
//!
//! A block whose command moved sharply from the block before is off the
//! level by more than the AR(1) says: the motors lag the command by 20 to
//! 50 ms, the controller's transient is not aligned with the block's
//! edges, and the curve's local slope is least known away from the
//! level. On the 16 real flights (docs/thrust.md, "The track's stated
//! sd") a block's distance from the median of its 12 neighbours has an
//! rms of 1.3 % where `|x1_b - x1_(b-1)| < 0.02`, 3.1 % at 0.08 to 0.12
//! and 8 % at 0.2 to 0.3; least squares gives `r^2 = 1.7e-4 + (0.31
//! Dx1)^2`. A block's own variance in the track gains `(STEP_SD Dx1)^2`
//! with [`STEP_SD`] that slope times a safety factor of 1.3.

use super::noise::BlockNoise;

/// The short lag, s: past the AR(1)'s correlation (a block or two) and
/// where the real flights' semi-variograms level off (8 to 30 s).
pub const SHORT_LAG_S: f64 = 10.0;
/// The long lag, s.
pub const LONG_LAG_S: f64 = 60.0;
/// Pairs of memory of each mean square.
pub const HORIZON: f64 = 600.0;
/// Pairs the prior is worth.
pub const PRIOR_WEIGHT: f64 = 20.0;
/// The prior's `h(L1)` beyond the walk: none (learned on the real
/// flights: 0 on 11 of the 13 with a track).
pub const PRIOR_SLOW_VAR: f64 = 0.0;
/// The prior's random walk, per s: 1.7 % in a minute (0.4 to 2.3 %
/// learned on the real flights).
pub const PRIOR_WALK: f64 = 5e-6;
/// The block's extra sd per unit step of `ln cbar` from the block before
/// (module docs: 0.31 measured, times 1.3).
pub const STEP_SD: f64 = 0.4;
/// A pair beyond this many times the current rms counts at the clip.
pub const CLIP: f64 = 4.0;

/// The two means of a regime's block times that the random walk needs
/// (blocks added in time order; any time origin, `D` does not depend on it).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Clock {
    n: f64,
    sum_t: f64,
    /// `sum_ij min(t_i, t_j)`.
    sum_min: f64,
}

impl Clock {
    /// Adds a block at time `t` (not earlier than the last).
    pub fn add(&mut self, t: f64) {
        self.sum_min += 2.0 * self.sum_t + t;
        self.sum_t += t;
        self.n += 1.0;
    }

    /// `D` of a block at `t` (not earlier than the regime's blocks), per
    /// unit `q` (module docs); 0 for an empty regime.
    pub fn walk_to(&self, t: f64) -> f64 {
        if self.n == 0.0 {
            return 0.0;
        }
        (t - 2.0 * self.sum_t / self.n + self.sum_min / (self.n * self.n)).max(0.0)
    }

    /// The level of `later` against this one, per unit `q`: `later` is
    /// either every block after this regime's or, `grown`, this regime
    /// with more blocks after it.
    pub fn walk_of(&self, later: &Clock, grown: bool) -> f64 {
        if self.n == 0.0 || later.n == 0.0 {
            return 0.0;
        }
        let (a, r) = (later, self);
        // a grown regime shares this one's blocks: min over the shared
        // pairs is this one's own, over the rest the earlier time
        let cross = if grown {
            (r.sum_min + (a.n - r.n) * r.sum_t) / (a.n * r.n)
        } else {
            r.sum_t / r.n
        };
        let v = a.sum_min / (a.n * a.n) - 2.0 * cross + r.sum_min / (r.n * r.n);
        v.max(0.0)
    }
}

/// The slow part's two constants, learned from the lagged pairs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drift {
    /// The stationary slow variance `sigma^2`.
    pub slow_var: f64,
    /// The random walk's rate `q`, per s.
    pub walk: f64,
}

/// The two mean squares of the lagged pairs.
#[derive(Debug, Clone)]
pub struct DriftLearner {
    ms: [f64; 2],
    w: [f64; 2],
}

impl Default for DriftLearner {
    fn default() -> Self {
        Self {
            ms: [
                PRIOR_SLOW_VAR + PRIOR_WALK * SHORT_LAG_S,
                PRIOR_SLOW_VAR + PRIOR_WALK * LONG_LAG_S,
            ],
            w: [PRIOR_WEIGHT; 2],
        }
    }
}

impl DriftLearner {
    /// The lags, s.
    pub const LAGS: [f64; 2] = [SHORT_LAG_S, LONG_LAG_S];

    /// Takes the difference `d` of two learned blocks `LAGS[lag]` apart,
    /// given the fast noise now (its part is taken out when read).
    pub fn push(&mut self, lag: usize, d: f64, fast: &BlockNoise, block_s: f64) {
        if !d.is_finite() || lag >= 2 {
            return;
        }
        let total = self.ms[lag] + ar1_part(fast, Self::LAGS[lag], block_s);
        let d2 = (d * d).min(CLIP * CLIP * total);
        let keep = 1.0 - 1.0 / HORIZON;
        self.w[lag] = self.w[lag] * keep + 1.0;
        // kept net of the fast part at the time of the pair
        let h = d2 - ar1_part(fast, Self::LAGS[lag], block_s);
        self.ms[lag] += (h - self.ms[lag]) / self.w[lag];
    }

    /// The slow part now (module docs).
    pub fn drift(&self) -> Drift {
        let [h1, h2] = self.ms.map(|h| h.max(0.0));
        let [l1, l2] = Self::LAGS;
        let walk = (h2 - h1).max(0.0) / (l2 - l1);
        Drift {
            slow_var: (h1 - walk * l1).max(0.0) / 2.0,
            walk,
        }
    }
}

/// The AR(1)'s part of `E d_L^2`: `2 s^2 (1 - rho^(L / block_s))`.
fn ar1_part(fast: &BlockNoise, lag_s: f64, block_s: f64) -> f64 {
    let k = (lag_s / block_s).round() as i32;
    2.0 * fast.sd * fast.sd * (1.0 - fast.rho.powi(k))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    #[test]
    fn the_walk_of_a_block_after_a_regime_is_its_distance_less_a_third_of_the_span() {
        // GIVEN a regime of blocks every 0.5 s over 0..100 s
        let mut c = Clock::default();
        for k in 0..=200 {
            c.add(0.5 * k as f64);
        }
        // THEN a block at 150 s is 50 s + 100 s / 3 of walk away (uniform times)
        assert!((c.walk_to(150.0) - (50.0 + 100.0 / 3.0)).abs() < 0.3);
        // AND the regime itself against itself has none
        assert!(c.walk_of(&c, true).abs() < 1e-9);
        // AND a later regime over 200..300 s is 100 s + 2 * 100 / 3 of walk away
        let mut a = Clock::default();
        for k in 0..=200 {
            a.add(200.0 + 0.5 * k as f64);
        }
        assert!((c.walk_of(&a, false) - (100.0 + 200.0 / 3.0)).abs() < 0.5);
    }

    #[test]
    fn a_random_walk_and_a_slow_part_are_measured_through_the_fast_noise() {
        // GIVEN y = e + u + r: e white (sd 1 %), u slow (sd 1.5 %, new every 5 s), r a walk of q = 2e-5 per s
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut n = || -> f64 { StandardNormal.sample(&mut rng) };
        let (dt, q) = (0.5f64, 2e-5f64);
        let fast = BlockNoise { sd: 0.01, rho: 0.0 };
        let mut ys = Vec::new();
        let (mut r, mut u) = (0.0, 0.0);
        for k in 0..40_000 {
            if k % 10 == 0 {
                u = 0.015 * n();
            }
            r += (q * dt).sqrt() * n();
            ys.push(r + u + 0.01 * n());
        }
        let mut l = DriftLearner::default();
        for (i, y) in ys.iter().enumerate() {
            for (lag, s) in DriftLearner::LAGS.iter().enumerate() {
                let k = (s / dt) as usize;
                if i >= k {
                    l.push(lag, y - ys[i - k], &fast, dt);
                }
            }
        }
        // THEN the walk and the slow variance come out within their scatter
        let d = l.drift();
        assert!((d.walk / q - 1.0).abs() < 0.5, "{d:?}");
        assert!((d.slow_var / 0.015f64.powi(2) - 1.0).abs() < 0.5, "{d:?}");
    }
}
