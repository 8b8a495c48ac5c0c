//! The motors' imbalance: the evidence that tells a loss of thrust on one
//! motor from a payload.
//!
//! Per block, each motor's log share about the motors' mean log share,
//!
//! ```text
//! r_i = ln c_i - (1/n) sum_k ln c_k,       rms = sqrt((1/n) sum_i r_i^2)
//! ```
//!
//! A payload (at the centre) scales every motor's thrust alike: `r` does
//! not move, `y` does. A motor `k` that keeps only `1 - L` of its thrust
//! must be commanded `g = 1 / (1 - L)` times its share to hold attitude
//! (the attitude loop equalises the effective thrusts), so
//!
//! ```text
//! dr_k = (n - 1)/n ln g,   dr_i = -(1/n) ln g  (i != k),
//! dy   = ln((n - 1 + g) / n)                  (the collective rises too)
//! ```
//!
//! A motor losing 40 % on a quad moves `r_k` by +0.38 and `y` by +0.154,
//! which the `y` channel alone would call a +17 % payload. Each motor's
//! `r_i` is scanned for a step by [`super::shift`] at its own AR(1) noise;
//! the statistic is the largest over the motors (the one-motor hypothesis)
//! and its threshold pays for `n` series. Inverting the motor's step gives
//! the loss `L = 1 - exp(-n dr_k / (n - 1))` and the `dy` it explains, so a
//! decider can compare it with the step in `y`: a loss explains it, a
//! payload leaves `r` still. A payload hung off the centre moves `r` on
//! several motors at once, with opposite signs, and explains no `dy`.

use super::noise::BlockNoise;
use super::shift::{Shift, ShiftScan};
use crate::estimate::fuse::Gaussian;
use crate::sample::MAX_MOTORS;

/// Each motor's log share about the mean log share (module docs); None
/// for a collective demand, fewer than two motors or a share not positive.
pub fn deviations(shares: &[f64]) -> Option<[f64; MAX_MOTORS]> {
    let n = shares.len();
    if !(2..=MAX_MOTORS).contains(&n) || shares.iter().any(|c| !(c.is_finite() && *c > 0.0)) {
        return None;
    }
    let mut r = [0.0; MAX_MOTORS];
    for (o, c) in r.iter_mut().zip(shares) {
        *o = c.ln();
    }
    let mean = r[..n].iter().sum::<f64>() / n as f64;
    for o in &mut r[..n] {
        *o -= mean;
    }
    Some(r)
}

/// The root mean square of the first `n` deviations.
pub fn rms(r: &[f64; MAX_MOTORS], n: usize) -> f64 {
    let n = n.clamp(1, MAX_MOTORS);
    (r[..n].iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt()
}

/// The evidence of a loss of thrust on one motor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustLossEvidence {
    /// The motor whose share moved most (0-based, in output order).
    pub motor: usize,
    /// Its step in `r`, with its variance.
    pub shift: Gaussian,
    /// Blocks since the step.
    pub after: usize,
    /// The statistic (largest over the motors).
    pub stat: f64,
    /// The threshold it is decided at.
    pub threshold: f64,
    /// The share of that motor's thrust lost, `L` (negative: it gained).
    pub loss_fraction: f64,
    /// The step in `y` the loss explains, `ln((n - 1 + g) / n)`.
    pub explained_log_change: f64,
}

impl ThrustLossEvidence {
    /// The statistic reached the threshold.
    pub fn decided(&self) -> bool {
        self.stat > self.threshold
    }
}

/// The largest step among the motors' deviation series.
///
/// `series[i]` is motor `i`'s `r` over the regime's latest blocks (oldest
/// first), `noise[i]` its noise, `threshold` the scan's for all motors.
pub fn scan_motors(
    scan: &ShiftScan,
    series: &[Vec<f64>],
    noise: &[BlockNoise],
    threshold: f64,
) -> Option<ThrustLossEvidence> {
    let n = series.len();
    let best: Option<(usize, Shift)> = series
        .iter()
        .zip(noise)
        .enumerate()
        .filter_map(|(i, (s, nz))| scan.scan(s, nz).map(|sh| (i, sh)))
        .max_by(|a, b| a.1.stat.total_cmp(&b.1.stat));
    let (motor, sh) = best?;
    Some(evidence(motor, n, &sh, threshold))
}

/// The evidence of motor `motor`'s step `shift` among `n` motors: the
/// loss and the collective's step it explains (module docs).
pub fn evidence(motor: usize, n: usize, shift: &Shift, threshold: f64) -> ThrustLossEvidence {
    let nf = n.max(2) as f64;
    let g = (shift.delta.mean * nf / (nf - 1.0)).exp();
    ThrustLossEvidence {
        motor,
        shift: shift.delta,
        after: shift.after,
        stat: shift.stat,
        threshold,
        loss_fraction: 1.0 - 1.0 / g,
        explained_log_change: ((nf - 1.0 + g) / nf).ln(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimate::thrust::config::ThrustConfig;

    #[test]
    fn a_motor_losing_40_percent_moves_its_share_and_explains_the_collective() {
        // GIVEN a quad whose motor 2 must be commanded 1 / 0.6 of the others
        let before = deviations(&[0.3, 0.3, 0.3, 0.3]).unwrap();
        let after = deviations(&[0.3, 0.3, 0.5, 0.3]).unwrap();
        assert_eq!(rms(&before, 4), 0.0);
        let dr = after[2] - before[2];
        assert!((dr - 0.75 * (1.0f64 / 0.6).ln()).abs() < 1e-12);
        // WHEN its series steps by that much
        let mut s2 = vec![before[2]; 20];
        s2.extend([after[2]; 4]);
        let series: Vec<Vec<f64>> = (0..4)
            .map(|i| if i == 2 { s2.clone() } else { vec![0.0; 24] })
            .collect();
        let noise = [BlockNoise { sd: 0.01, rho: 0.0 }; 4];
        let scan = ShiftScan::plain(&ThrustConfig::default());
        let e = scan_motors(&scan, &series, &noise, 30.0).unwrap();
        // THEN the motor, the loss and the collective's step come out
        assert_eq!(e.motor, 2);
        assert!(e.decided());
        assert!((e.loss_fraction - 0.4).abs() < 1e-9, "{e:?}");
        // the shares sum to 1.4 against 1.2 before
        assert!((e.explained_log_change - (1.4f64 / 1.2).ln()).abs() < 1e-9);
    }

    #[test]
    fn no_deviations_without_motors() {
        assert_eq!(deviations(&[0.3]), None);
        assert_eq!(deviations(&[0.3, 0.0]), None);
        assert_eq!(deviations(&[0.3, f64::NAN]), None);
    }
}
