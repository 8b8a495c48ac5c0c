//! The ratio of a change-free span pooled over its segments: what the
//! pipeline publishes as "the mass since take-off or since the last
//! decided change".
//!
//! A span (since take-off, or since the last decided change) is cut into
//! segments by things that are not changes of mass: a flight-mode change
//! under `input.reference_source = "auto"` (the exogenous reference
//! changes family), a new IMU rate (the model's discretisation changes), a
//! gap. Each segment `k = 1..n` has, per axis, its own IV ratio `a_k` with
//! the square of its published sd `v_k` ([`super::record::published`]).
//! Reporting the last one alone throws the others away; they are pooled
//! by inverse variance,
//!
//! ```text
//! W = sum_k 1 / v_k,   a = (sum_k a_k / v_k) / W,   V_0 = 1 / W
//! ```
//!
//! and their scatter about `a` is checked against their sds,
//!
//! ```text
//! chi2 = sum_k (a_k - a)^2 / v_k   on   dof = n - 1,
//! ```
//!
//! which is chi-square on `dof` if every `v_k` is right. The block
//! jackknife behind `v_k` is right in the bulk of real flights but heavy
//! tailed (issue 17: on peterbarker_1 chi2 17 to 22 on 7 to 11 dof), so
//! the pooled variance is inflated by the Birge factor when the segments
//! disagree more than their sds allow:
//!
//! ```text
//! F = max(1, sqrt(chi2 / dof)),   V = F^2 V_0   (F = 1 for n = 1)
//! ```
//!
//! `F^2 V_0` is the variance of the weighted mean when every `v_k` is off
//! by the one common factor `F^2` (the scale estimated from the scatter);
//! `max(1, .)` never lets a lucky agreement shrink the stated sds. With
//! `n = 1` the pool is the segment's ratio itself, bit for bit, so a
//! flight of one segment publishes exactly what it did before pooling.
//!
//! Only ratios that are estimates are pooled ([`crate::model::is_ratio_estimate`]:
//! a ratio at its floor is a boundary value, not a measurement, and the
//! summary reports none there) and only finite positive variances.
//!
//! **Why the segments can be pooled as independent.** Segments of one
//! span share the vehicle's drag law, and so its one true ratio
//! `a = lambda / m`: that is what is estimated, not a nuisance correlating
//! them. Their errors come from disjoint stretches of noise and
//! manoeuvring (the IV's residuals), which are independent at the
//! segment lengths here (tens of seconds, against a drag time constant
//! of seconds). The calibration's uncertainty does correlate the segments'
//! MASSES (one law for all), which is why the pooling is of the ratios
//! and the mass map turns the pooled ratio into a mass once
//! ([`super::mass_map`]), with the law's uncertainty counted once.

use crate::estimate::fuse::{Gaussian, fuse};
use crate::model::is_ratio_estimate;

/// One axis's ratio pooled over a span's segments.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pooled {
    /// The pooled ratio with its variance, inflated by `factor^2`, 1/s.
    pub ratio: Gaussian,
    /// Segments pooled (those with an estimate on this axis).
    pub segments: usize,
    /// `chi2 = sum (a_k - a)^2 / v_k` (0 for one segment).
    pub chi2: f64,
    /// `n - 1`.
    pub dof: usize,
    /// The Birge factor the sd was multiplied by, `>= 1`.
    pub factor: f64,
}

/// The pool of one axis's segment ratios (module docs); None without any
/// ratio that is an estimate.
pub fn pool(ratios: impl IntoIterator<Item = Gaussian>) -> Option<Pooled> {
    let usable: Vec<Gaussian> = ratios
        .into_iter()
        .filter(|r| is_ratio_estimate(r.mean) && r.var.is_finite() && r.var > 0.0)
        .collect();
    if let [one] = usable[..] {
        return Some(Pooled {
            ratio: one,
            segments: 1,
            chi2: 0.0,
            dof: 0,
            factor: 1.0,
        });
    }
    if usable.is_empty() {
        return None;
    }
    // the inverse-variance mean, `V_0 = 1 / sum 1 / v_k`
    let mean = fuse(&usable)?;
    let chi2: f64 = usable
        .iter()
        .map(|r| (r.mean - mean.mean).powi(2) / r.var)
        .sum();
    let dof = usable.len() - 1;
    let factor = (chi2 / dof as f64).sqrt().max(1.0);
    Some(Pooled {
        ratio: Gaussian::new(mean.mean, factor * factor * mean.var),
        segments: usable.len(),
        chi2,
        dof,
        factor,
    })
}

/// [`pool`] per axis over segments' published ratios (one vector per
/// segment, one entry per axis).
pub fn pool_axes<'a>(
    axes: usize,
    segments: impl Iterator<Item = &'a [Option<Gaussian>]> + Clone,
) -> Vec<Option<Pooled>> {
    (0..axes)
        .map(|i| pool(segments.clone().filter_map(|s| s.get(i).copied().flatten())))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// GIVEN two segments of equal sd THEN the pool is their mean with the
    /// sd over sqrt(2), uninflated while they agree (chi2 < dof).
    #[test]
    fn two_equal_sds_give_the_mean_and_sd_over_root_two() {
        let p = pool([Gaussian::new(0.30, 0.01), Gaussian::new(0.32, 0.01)]).unwrap();
        assert!((p.ratio.mean - 0.31).abs() < 1e-12, "{p:?}");
        assert!((p.ratio.sd() - 0.1 / 2f64.sqrt()).abs() < 1e-12, "{p:?}");
        // chi2 = 2 (0.01^2 / 0.01) = 0.02 on 1 dof: no inflation
        assert!((p.chi2 - 0.02).abs() < 1e-12 && p.dof == 1 && p.factor == 1.0);
    }

    /// GIVEN two segments further apart than their sds THEN the sd is
    /// inflated by sqrt(chi2 / dof): here `d = 0.4`, sd 0.1 each, so
    /// chi2 = 2 (0.2 / 0.1)^2 = 8 and the sd is sqrt(8) 0.1 / sqrt(2) = 0.2.
    #[test]
    fn scattered_segments_inflate_the_sd_by_the_birge_factor() {
        let p = pool([Gaussian::new(0.2, 0.01), Gaussian::new(0.6, 0.01)]).unwrap();
        assert!((p.ratio.mean - 0.4).abs() < 1e-12);
        assert!((p.chi2 - 8.0).abs() < 1e-9 && (p.factor - 8f64.sqrt()).abs() < 1e-9);
        assert!((p.ratio.sd() - 0.2).abs() < 1e-9, "{p:?}");
    }

    /// GIVEN unequal sds THEN the weights are the inverse variances.
    #[test]
    fn unequal_sds_weigh_by_inverse_variance() {
        let p = pool([Gaussian::new(0.3, 0.01), Gaussian::new(0.33, 0.04)]).unwrap();
        let w = 1.0 / 0.01 + 1.0 / 0.04;
        assert!((p.ratio.mean - (0.3 / 0.01 + 0.33 / 0.04) / w).abs() < 1e-12);
        assert!((p.ratio.var - 1.0 / w).abs() < 1e-15);
    }

    /// GIVEN one segment THEN its ratio bit for bit; GIVEN ratios at the
    /// floor or without a variance THEN they are left out.
    #[test]
    fn one_segment_is_itself_and_non_estimates_are_left_out() {
        let r = Gaussian::new(0.123_456_789, 0.000_987_654_321);
        let floor = Gaussian::new(1e-4, 0.01);
        let no_var = Gaussian::new(0.5, f64::NAN);
        let p = pool([floor, r, no_var]).unwrap();
        assert_eq!(p.ratio, r);
        assert_eq!((p.segments, p.dof, p.factor), (1, 0, 1.0));
        assert!(pool([floor]).is_none() && pool([]).is_none());
    }

    /// GIVEN segments with an axis missing in some THEN each axis pools
    /// the segments that have it.
    #[test]
    fn each_axis_pools_the_segments_that_have_it() {
        let g = |m| Some(Gaussian::new(m, 0.01));
        let segs = [vec![g(0.3), None], vec![g(0.5), g(0.2)]];
        let p = pool_axes(2, segs.iter().map(Vec::as_slice));
        assert_eq!(p[0].unwrap().segments, 2);
        assert_eq!(p[1].unwrap().segments, 1);
        assert!((p[0].unwrap().ratio.mean - 0.4).abs() < 1e-12);
    }
}
