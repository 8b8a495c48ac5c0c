//! The blocks' residual scale and serial correlation, as an AR(1):
//! measured from the differences of consecutive blocks, so that a slow
//! drift or a step in the level does not inflate it.
//!
//! For an AR(1) series `e_b = rho e_(b-1) + w_b` of variance `s^2`, the
//! differences `d_b = e_b - e_(b-1)` have
//!
//! ```text
//! Var d = 2 s^2 (1 - rho),    Cov(d_b, d_(b-1)) = -s^2 (1 - rho)^2
//! rho   = 1 + 2 Cov / Var,    s^2 = Var d / (2 (1 - rho))
//! ```
//!
//! Both moments are exponentially weighted (a horizon of [`HORIZON`]
//! blocks), start from a prior worth [`PRIOR_WEIGHT`] blocks, and skip a
//! difference beyond [`CLIP`] sd (a step, a burst). `rho` is clamped to
//! `[0, 0.9]` and `s` floored. The variance of the mean of `n` blocks is
//!
//! ```text
//! V(n) = s^2 / n^2 (n + 2 sum_(k=1)^(n-1) (n - k) rho^k)
//!      = s^2 / n ((1 + rho) / (1 - rho) - 2 rho (1 - rho^n) / (n (1 - rho)^2))
//! ```

/// Blocks of memory of the moments.
pub const HORIZON: f64 = 300.0;
/// Blocks the prior is worth.
pub const PRIOR_WEIGHT: f64 = 10.0;
/// Differences beyond this many sd are skipped.
pub const CLIP: f64 = 5.0;
/// Largest AR(1) coefficient taken.
pub const MAX_RHO: f64 = 0.9;

/// The scale and correlation of a block series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockNoise {
    /// Residual sd of one block.
    pub sd: f64,
    /// AR(1) coefficient of consecutive blocks.
    pub rho: f64,
}

impl BlockNoise {
    /// The variance of the mean of `n` consecutive blocks (module docs).
    pub fn var_of_mean(&self, n: usize) -> f64 {
        if n == 0 {
            return f64::INFINITY;
        }
        let (r, nf) = (self.rho, n as f64);
        let s2 = self.sd * self.sd;
        if r <= 1e-12 {
            return s2 / nf;
        }
        let q = 1.0 - r;
        s2 / nf * ((1.0 + r) / q - 2.0 * r * (1.0 - r.powi(n as i32)) / (nf * q * q))
    }
}

/// The moments of the differences, learned block by block.
#[derive(Debug, Clone)]
pub struct NoiseLearner {
    floor: f64,
    w: f64,
    var_d: f64,
    w_c: f64,
    cov_d: f64,
    last: Option<f64>,
    last_d: Option<f64>,
}

impl NoiseLearner {
    /// A learner with the prior `prior` and the sd floor `floor`.
    pub fn new(prior: BlockNoise, floor: f64) -> Self {
        let s2 = prior.sd * prior.sd;
        let q = 1.0 - prior.rho;
        Self {
            floor,
            w: PRIOR_WEIGHT,
            var_d: 2.0 * s2 * q,
            w_c: PRIOR_WEIGHT,
            cov_d: -s2 * q * q,
            last: None,
            last_d: None,
        }
    }

    /// Breaks the chain of differences (a new regime or segment).
    pub fn restart(&mut self) {
        self.last = None;
        self.last_d = None;
    }

    /// Takes the next block's residual (NaN or inf are skipped and break the chain).
    pub fn push(&mut self, e: f64) {
        if !e.is_finite() {
            self.restart();
            return;
        }
        let d = self.last.replace(e).map(|prev| e - prev);
        self.push_difference(d);
        self.last = Some(e);
    }

    /// Takes the next difference of consecutive blocks directly (None, or
    /// a value not finite, breaks the chain): for a series whose level the
    /// caller recomputes with parameters that move, the difference of two
    /// blocks taken with the same parameters.
    pub fn push_difference(&mut self, d: Option<f64>) {
        let Some(d) = d.filter(|d| d.is_finite()) else {
            self.last_d = None;
            return;
        };
        if d * d > CLIP * CLIP * self.var_d {
            self.last_d = None;
            return;
        }
        let keep = 1.0 - 1.0 / HORIZON;
        self.w = self.w * keep + 1.0;
        self.var_d += (d * d - self.var_d) / self.w;
        if let Some(pd) = self.last_d {
            self.w_c = self.w_c * keep + 1.0;
            self.cov_d += (d * pd - self.cov_d) / self.w_c;
        }
        self.last_d = Some(d);
    }

    /// The white scale of the differences, `s_w^2 = Var d / 2`, with no
    /// correlation (the change test's model, which its measured contrasts
    /// scale: [`super::contrast`]).
    pub fn white(&self) -> BlockNoise {
        BlockNoise {
            sd: (0.5 * self.var_d).max(0.0).sqrt().max(self.floor),
            rho: 0.0,
        }
    }

    /// The scale and correlation now.
    pub fn noise(&self) -> BlockNoise {
        let r = if self.var_d > 0.0 {
            self.cov_d / self.var_d
        } else {
            0.0
        };
        let rho = (1.0 + 2.0 * r).clamp(0.0, MAX_RHO);
        let s2 = self.var_d / (2.0 * (1.0 - rho));
        BlockNoise {
            sd: s2.max(0.0).sqrt().max(self.floor),
            rho,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    #[test]
    fn var_of_mean_matches_the_sum() {
        let n = BlockNoise { sd: 0.02, rho: 0.6 };
        for k in [1usize, 2, 5, 40] {
            let sum: f64 = (1..k)
                .map(|j| 2.0 * (k - j) as f64 * 0.6f64.powi(j as i32))
                .sum();
            let direct = 0.0004 * (k as f64 + sum) / (k * k) as f64;
            assert!((n.var_of_mean(k) / direct - 1.0).abs() < 1e-9, "{k}");
        }
        assert_eq!(BlockNoise { sd: 1.0, rho: 0.0 }.var_of_mean(4), 0.25);
    }

    #[test]
    fn an_ar1_series_is_measured_through_a_drift_and_a_step() {
        // GIVEN an AR(1) series, sd 0.02, rho 0.5, with a drift and a step
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut l = NoiseLearner::new(BlockNoise { sd: 0.05, rho: 0.0 }, 0.001);
        let mut e = 0.0;
        let w = 0.02 * (1.0f64 - 0.25).sqrt();
        for b in 0..3000 {
            let z: f64 = StandardNormal.sample(&mut rng);
            e = 0.5 * e + w * z;
            let level = 1e-5 * b as f64 + if b > 1500 { 0.1 } else { 0.0 };
            l.push(e + level);
        }
        // THEN the scale and the correlation come out
        let n = l.noise();
        assert!((n.sd / 0.02 - 1.0).abs() < 0.15, "{n:?}");
        assert!((n.rho - 0.5).abs() < 0.15, "{n:?}");
    }
}
