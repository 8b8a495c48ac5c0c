//! The change test's own contrasts measured on past blocks: the honest
//! scale of the test whatever the spectrum of the blocks' error.
//!
//! The AR(1) of [`super::noise`] is measured on consecutive differences;
//! an error with a slow part besides the fast one (the climbs' inflow, a
//! curve error that follows the command, the controller's slow modes)
//! is not an AR(1), and the variance of a mean of 40 blocks it gives can
//! be off several times. So on the learned blocks of the current regime
//! (older than the test's window, so no undecided change is in them) the
//! very contrast the test takes, `c(a) = mean(last a) - mean(the b
//! before)` (`b` up to `ref_blocks`, at least `min_before`), is computed at
//! each block and its mean square, in units of the model's variance at
//! `(a, b)`, kept (an
//! exponential horizon of [`HORIZON`] blocks, a contrast beyond [`CLIP`]
//! times the current sd counted at the clip). The test then uses
//!
//! ```text
//! V(a, b) = V_w(a, b) * clamp(ms(e(a)^2 / V_w(a, b_c)), MIN_SCALE, MAX_SCALE)
//! e(a)    = max(|c(a)| - delta0, 0)
//! ```
//!
//! with `delta0` the test's smallest change worth deciding
//! ([`super::shift`]): the scale is measured on the very statistic the
//! test takes, so it counts what the test would see of the past flight
//! and not the shifts below `delta0` it already tolerates. It is never
//! below 1 (the white model).
//!
//! ```text
//! ```
//!
//! with `V_w` the white-noise variance at the differences' scale
//! (`s_w^2 = Var d / 2`): the contrasts measure all the correlation. Until
//! they are measured (the first `min_before + a` learned blocks of a
//! flight) the scale is the prior [`PRIOR_SCALE`], worth
//! [`PRIOR_WEIGHT`] contrasts, which errs wide.

use super::shift::ShiftScan;

/// Blocks of memory of the mean squares.
pub const HORIZON: f64 = 600.0;
/// Contrasts the prior is worth.
pub const PRIOR_WEIGHT: f64 = 10.0;
/// The prior scale (module docs).
pub const PRIOR_SCALE: f64 = 2.0;
/// Smallest scale taken.
pub const MIN_SCALE: f64 = 1.0;
/// Largest scale taken.
pub const MAX_SCALE: f64 = 50.0;
/// A contrast beyond this many sd counts at this many sd.
pub const CLIP: f64 = 4.0;

/// The mean square of the contrasts for each `a`.
#[derive(Debug, Clone)]
pub struct ContrastNoise {
    min_after: usize,
    min_before: usize,
    ref_blocks: usize,
    min_change: f64,
    ratio: Vec<f64>,
    w: Vec<f64>,
}

impl ContrastNoise {
    /// For the contrasts `scan` takes.
    pub fn new(scan: &ShiftScan) -> Self {
        let n = scan.candidates();
        Self {
            min_after: scan.min_after,
            min_before: scan.min_before,
            ref_blocks: scan.ref_blocks,
            min_change: scan.min_change,
            ratio: vec![PRIOR_SCALE; n],
            w: vec![PRIOR_WEIGHT; n],
        }
    }

    /// Takes the contrasts that end at the last of `y` (the regime's
    /// learned blocks, oldest first), at the model variance `model(a, b)`.
    pub fn push(&mut self, y: &[f64], model: impl Fn(usize, usize) -> f64) {
        let n = y.len();
        let keep = 1.0 - 1.0 / HORIZON;
        for (k, (r, w)) in self.ratio.iter_mut().zip(&mut self.w).enumerate() {
            let a = self.min_after + k;
            let b = n.saturating_sub(a).min(self.ref_blocks);
            if b < self.min_before {
                continue;
            }
            let after = y[n - a..].iter().sum::<f64>() / a as f64;
            let before = y[n - a - b..n - a].iter().sum::<f64>() / b as f64;
            let v = model(a, b);
            let excess = ((after - before).abs() - self.min_change).max(0.0);
            let q = (excess * excess / v).min(CLIP * CLIP * *r);
            if q.is_finite() && v > 0.0 {
                *w = *w * keep + 1.0;
                *r += (q - *r) / *w;
            }
        }
    }

    /// The scale of the model variance for `a` blocks after (module docs).
    pub fn scale(&self, a: usize) -> f64 {
        a.checked_sub(self.min_after)
            .and_then(|k| self.ratio.get(k))
            .map_or(PRIOR_SCALE, |r| r.clamp(MIN_SCALE, MAX_SCALE))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimate::thrust::config::ThrustConfig;
    use crate::estimate::thrust::noise::BlockNoise;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    #[test]
    fn a_slow_error_the_ar1_misses_is_measured() {
        // GIVEN white blocks of sd 0.01 plus a slow sine of amplitude 0.02
        // (period 40 blocks), which the differences barely see
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let model = BlockNoise { sd: 0.01, rho: 0.0 };
        let var = |a: usize, b: usize| model.var_of_mean(a) + model.var_of_mean(b);
        let scan = ShiftScan::plain(&ThrustConfig::default());
        let mut c = ContrastNoise::new(&scan);
        let mut y = Vec::new();
        for b in 0..3000 {
            let z: f64 = StandardNormal.sample(&mut rng);
            y.push(0.01 * z + 0.02 * (b as f64 * std::f64::consts::TAU / 40.0).sin());
            let from = y.len().saturating_sub(48);
            c.push(&y[from..], var);
        }
        // THEN the contrast of 8 blocks is scaled up several times
        assert!(c.scale(8) > 6.0, "{}", c.scale(8));
        assert_eq!(c.scale(100), PRIOR_SCALE);

        // GIVEN white blocks only THEN the scale stays near 1
        let mut c = ContrastNoise::new(&scan);
        let mut y = Vec::new();
        for _ in 0..3000 {
            let z: f64 = StandardNormal.sample(&mut rng);
            y.push(0.01 * z);
            let from = y.len().saturating_sub(48);
            c.push(&y[from..], var);
        }
        assert!(
            c.scale(2) < 1.3 && c.scale(8) < 1.3,
            "{} {}",
            c.scale(2),
            c.scale(8)
        );
    }
}
