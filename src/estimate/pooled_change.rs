//! The relative change of the ratio between two parts of the data, pooled
//! over axes: the one statistic behind the change scan
//! ([`super::change`]), the confirmation of a split and the comparison of
//! two flights (`crate::decide::change_decider`).
//!
//! Per axis `i`, the parts' ratios `b_i` (before) and `a_i` (after) with
//! variances `V(b_i)`, `V(a_i)` give, relative to a reference ratio `c_i`
//! (the segment's for the scan, `b_i` elsewhere),
//!
//! ```text
//! r_i = (a_i - b_i) / c_i,       v_i = (V(a_i) + V(b_i)) / c_i^2
//! ```
//!
//! (the parts are independent). The axes are pooled by inverse variance,
//!
//! ```text
//! w = sum(1 / v_i),   r = sum(r_i / v_i) / w,   sd(r) = 1 / sqrt(w)
//! ```
//!
//! and the statistic is `T = r^2 w = (r / sd(r))^2`: chi-square with one
//! degree of freedom on an unchanged vehicle (a two-part GLR with known
//! variance). An axis whose `r_i` or `v_i` is not finite, or whose `v_i`
//! is not positive, carries no information and is left out.

use super::fuse::Gaussian;

/// One axis's two parts, as [`pool`] takes them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisParts {
    /// The part before (a ratio, or its offset from a common value), 1/s.
    pub before: Gaussian,
    /// The part after, on the same footing, 1/s.
    pub after: Gaussian,
    /// The ratio the change is relative to, `c_i`, 1/s.
    pub reference: f64,
}

/// The pooled relative change `r` and its information `w` (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PooledChange {
    /// `r`, relative change of the ratio.
    pub rel: f64,
    /// `w = 1 / V(r)`.
    pub information: f64,
}

impl PooledChange {
    /// `T = r^2 w` (chi-square scale).
    pub fn stat(&self) -> f64 {
        self.rel * self.rel * self.information
    }

    /// `r` with its variance `1 / w`.
    pub fn gaussian(&self) -> Gaussian {
        Gaussian::new(self.rel, 1.0 / self.information)
    }
}

/// The pooled relative change over axes; `None` when no axis carries
/// information.
pub fn pool(axes: impl IntoIterator<Item = AxisParts>) -> Option<PooledChange> {
    let (mut w, mut wr) = (0.0, 0.0);
    for p in axes {
        let c = p.reference;
        let r = (p.after.mean - p.before.mean) / c;
        let v = (p.after.var + p.before.var) / (c * c);
        if v.is_finite() && v > 0.0 && r.is_finite() {
            w += 1.0 / v;
            wr += r / v;
        }
    }
    (w > 0.0).then(|| PooledChange {
        rel: wr / w,
        information: w,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis(b: f64, a: f64, var: f64) -> AxisParts {
        AxisParts {
            before: Gaussian::new(b, var),
            after: Gaussian::new(a, var),
            reference: b,
        }
    }

    /// GIVEN two axes of equal precision WHEN pooled THEN `r` is their mean
    /// and `w` the sum of their informations.
    #[test]
    fn equal_axes_average_and_add_information() {
        let p = pool([axis(1.0, 1.1, 0.5e-4), axis(1.0, 1.3, 0.5e-4)]).unwrap();
        assert!((p.rel - 0.2).abs() < 1e-12, "{p:?}");
        assert!((p.information - 2e4).abs() < 1e-6, "{p:?}");
        assert!((p.stat() - 0.04 * 2e4).abs() < 1e-6);
        assert!((p.gaussian().sd() - (0.5e-4f64).sqrt()).abs() < 1e-12);
    }

    /// GIVEN an axis with a zero, a NaN or an infinite variance WHEN pooled
    /// THEN it is left out, and nothing left gives no change.
    #[test]
    fn axes_without_information_are_left_out() {
        let good = axis(1.0, 1.1, 1e-4);
        let bad = [
            axis(1.0, 2.0, 0.0),
            axis(1.0, 2.0, f64::NAN),
            axis(0.0, 2.0, 1e-4),
        ];
        assert_eq!(pool(bad.iter().copied().chain([good])), pool([good]));
        assert_eq!(pool(bad), None);
        assert_eq!(pool([]), None);
    }
}
