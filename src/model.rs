//! The lateral model of Ho et al. (ICUAS 2017) and the mass it implies.
//!
//! In level flight the drag on the rotors gives the lateral specific force
//! `a_y = a v` with `a = lambda / m`, and `v' = g phi - a v`, `phi' = p`, so
//! the transfer function from roll rate `p` to `a_y` is `a g / (s (s + a))`.
//! Its Tustin discretisation with sample time `Ts` (paper eqs. 7, 8, 12) is
//!
//! ```text
//! y(t) = -alpha1 y(t-1) - alpha2 y(t-2) + beta1 u(t),  u(t) = p(t) + 2 p(t-1) + p(t-2)
//! beta1  = a g Ts^2 / (4 + 2 a Ts)
//! alpha1 = -8 / (4 + 2 a Ts)
//! alpha2 = (4 - 2 a Ts) / (4 + 2 a Ts)
//! ```
//!
//! Since `1 + alpha1 + alpha2 = 0` for every `a` (the pole at z = 1), the
//! estimators regress in the better-conditioned coordinates
//! `psi = (-(alpha1 + alpha2), alpha2, beta1)` on the regressors
//! `(y(t-1), y(t-1) - y(t-2), u(t))`; along the model curve `psi(a) =
//! (1, alpha2(a), beta1(a))`. The map is linear, so eq. 10 (weighted
//! nonlinear least squares of `a` from `theta` and its covariance) and
//! eq. 11 (its variance) are unchanged by it.

use crate::error::{EstimateError, Result};
use nalgebra::{Matrix3, Vector3};
use std::cell::RefCell;
use std::sync::OnceLock;

/// Standard gravity used by the model, m/s^2 (the paper's value).
pub const G: f64 = 9.81;

/// The lower end of [`LateralModel::fit_ratio`]'s search, 1/s. A ratio
/// below it is Gauss-Newton walking off the search towards zero (down to
/// about 1e-22): the data favour no drag at all (an attitude drift, a
/// reference that does not move the axis), which is no estimate of it.
pub const RATIO_FLOOR: f64 = 1e-3;

/// Whether a ratio `a` is an estimate: above [`RATIO_FLOOR`], finite.
pub fn is_ratio_estimate(a: f64) -> bool {
    a.is_finite() && a >= RATIO_FLOOR
}

/// The discrete lateral model at one sample time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LateralModel {
    /// Sample time, s.
    pub ts: f64,
    /// Gravity, m/s^2.
    pub g: f64,
}

/// The ratio `a = lambda / m` fitted from a parameter estimate (eqs. 10, 11).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RatioFit {
    /// The ratio, 1/s.
    pub a: f64,
    /// Its variance, 1/s^2.
    pub var_a: f64,
    /// The weighted misfit `(psi - psi(a))' P^-1 (psi - psi(a))` at the optimum.
    pub misfit: f64,
}

impl LateralModel {
    /// The model at sample time `ts` seconds with the paper's gravity.
    pub fn new(ts: f64) -> Self {
        Self { ts, g: G }
    }

    /// `(alpha1, alpha2, beta1)` of eq. 8 for the ratio `a`.
    pub fn theta(&self, a: f64) -> Vector3<f64> {
        let d = 4.0 + 2.0 * a * self.ts;
        Vector3::new(
            -8.0 / d,
            (4.0 - 2.0 * a * self.ts) / d,
            a * self.g * self.ts * self.ts / d,
        )
    }

    /// `d theta / d a`.
    pub fn dtheta(&self, a: f64) -> Vector3<f64> {
        let d = 4.0 + 2.0 * a * self.ts;
        let d2 = d * d;
        Vector3::new(
            16.0 * self.ts / d2,
            -16.0 * self.ts / d2,
            4.0 * self.g * self.ts * self.ts / d2,
        )
    }

    /// `psi(a) = (1, alpha2(a), beta1(a))`, the model curve in regression coordinates.
    pub fn psi(&self, a: f64) -> Vector3<f64> {
        theta_to_psi() * self.theta(a)
    }

    /// `d psi / d a`.
    pub fn dpsi(&self, a: f64) -> Vector3<f64> {
        theta_to_psi() * self.dtheta(a)
    }

    /// Eq. 10 and 11: the `a` whose `psi(a)` is nearest to `psi_hat` in the
    /// metric of the inverse covariance `cov_psi`, and its variance
    /// `(J' P^-1 J)^-1`. A coarse log-spaced search over 1e-3..1e3 1/s
    /// finds the basin, Gauss-Newton polishes it.
    pub fn fit_ratio(&self, psi_hat: &Vector3<f64>, cov_psi: &Matrix3<f64>) -> Result<RatioFit> {
        let info = cov_psi
            .try_inverse()
            .ok_or(EstimateError::Singular("parameter covariance"))?;
        self.fit_ratio_info(psi_hat, &info)
    }

    /// [`Self::fit_ratio`] given the information matrix `P^-1` instead of
    /// `P` (the segment solve has it without an inverse).
    pub fn fit_ratio_info(&self, psi_hat: &Vector3<f64>, info: &Matrix3<f64>) -> Result<RatioFit> {
        let info = *info;
        if !psi_hat.iter().chain(info.iter()).all(|v| v.is_finite()) {
            return Err(EstimateError::NonFinite {
                what: "parameter estimate",
            });
        }
        let cost_at = |psi: &Vector3<f64>| {
            let d = psi_hat - psi;
            (d.transpose() * info * d)[0]
        };
        let cost = |a: f64| cost_at(&self.psi(a));
        let mut best = (f64::INFINITY, 1.0);
        self.with_psi_grid(|grid| {
            for (a, psi) in ratio_grid().iter().zip(grid) {
                let c = cost_at(psi);
                if c < best.0 {
                    best = (c, *a);
                }
            }
        });
        let mut a = best.1;
        for _ in 0..50 {
            let j = self.dpsi(a);
            let jtj = (j.transpose() * info * j)[0];
            if jtj <= 0.0 || !jtj.is_finite() {
                return Err(EstimateError::Singular("ratio information"));
            }
            let step = (j.transpose() * info * (psi_hat - self.psi(a)))[0] / jtj;
            let next = (a + step).max(a * 0.1);
            let done = (next - a).abs() <= 1e-12 * a.abs().max(1e-9);
            a = next;
            if done {
                break;
            }
        }
        let j = self.dpsi(a);
        let jtj = (j.transpose() * info * j)[0];
        if jtj <= 0.0 || !jtj.is_finite() || a <= 0.0 {
            return Err(EstimateError::Singular("ratio information"));
        }
        Ok(RatioFit {
            a,
            var_a: 1.0 / jtj,
            misfit: cost(a),
        })
    }
}

/// Points of the coarse search of [`LateralModel::fit_ratio_info`].
const GRID: usize = 241;

/// The coarse search's ratios, log-spaced from [`RATIO_FLOOR`] = 1e-3 up
/// to 1e3 1/s: `10^(-3 + 6 i / 240)`, the same `powf` values in every fit,
/// so computed once (they were 3 % of a replay with estimation).
fn ratio_grid() -> &'static [f64; GRID] {
    static RATIOS: OnceLock<[f64; GRID]> = OnceLock::new();
    RATIOS.get_or_init(|| std::array::from_fn(|i| 10f64.powf(-3.0 + 6.0 * i as f64 / 240.0)))
}

/// `psi(a)` on [`ratio_grid`] and the `ts` and `g` bits of its model.
type PsiGrid = ([u64; 2], Box<[Vector3<f64>; GRID]>);

thread_local! {
    /// The grid of the model last asked: a replay fits hundreds of ratios
    /// with one model.
    static PSI_GRID: RefCell<Option<PsiGrid>> = const { RefCell::new(None) };
}

impl LateralModel {
    /// Calls `f` with `psi(a)` at every ratio of [`ratio_grid`] (the same
    /// values [`Self::psi`] gives, kept per model).
    fn with_psi_grid<R>(&self, f: impl FnOnce(&[Vector3<f64>; GRID]) -> R) -> R {
        let key = [self.ts.to_bits(), self.g.to_bits()];
        PSI_GRID.with_borrow_mut(|cache| {
            if cache.as_ref().is_none_or(|(k, _)| *k != key) {
                let grid = ratio_grid();
                let psi = Box::new(std::array::from_fn(|i| self.psi(grid[i])));
                *cache = Some((key, psi));
            }
            let (_, psi) = cache.as_ref().expect("just filled");
            f(psi)
        })
    }
}

/// The linear map `psi = M theta`.
pub fn theta_to_psi() -> Matrix3<f64> {
    Matrix3::new(-1.0, -1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
}

/// The inverse map `theta = M^-1 psi`.
pub fn psi_to_theta() -> Matrix3<f64> {
    Matrix3::new(-1.0, -1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn theta_matches_closed_form_and_has_unit_root() {
        let m = LateralModel::new(0.005);
        let a = 0.36 / 0.455;
        let t = m.theta(a);
        let d = 4.0 + 2.0 * a * 0.005;
        assert_relative_eq!(t[0], -8.0 / d);
        assert_relative_eq!(t[1], (4.0 - 2.0 * a * 0.005) / d);
        assert_relative_eq!(t[2], a * 9.81 * 0.005 * 0.005 / d);
        assert_relative_eq!(1.0 + t[0] + t[1], 0.0, epsilon = 1e-15);
        assert_relative_eq!(m.psi(a)[0], 1.0, epsilon = 1e-15);
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let m = LateralModel::new(0.01);
        for a in [0.1, 0.79, 3.0] {
            let h = 1e-6 * a;
            let fd = (m.theta(a + h) - m.theta(a - h)) / (2.0 * h);
            assert_relative_eq!(m.dtheta(a), fd, max_relative = 1e-6);
        }
    }

    #[test]
    fn psi_and_theta_maps_are_inverse() {
        assert_relative_eq!(theta_to_psi() * psi_to_theta(), Matrix3::identity());
    }

    #[test]
    fn fit_ratio_recovers_a_from_exact_theta_with_variance_eq11() {
        let m = LateralModel::new(0.005);
        let a = 0.7058;
        let cov = Matrix3::from_diagonal(&Vector3::new(1e-8, 1e-8, 1e-12));
        let fit = m.fit_ratio(&m.psi(a), &cov).unwrap();
        assert_relative_eq!(fit.a, a, max_relative = 1e-9);
        let j = m.dpsi(a);
        let expect = 1.0 / (j.transpose() * cov.try_inverse().unwrap() * j)[0];
        assert_relative_eq!(fit.var_a, expect, max_relative = 1e-9);
        assert!(fit.misfit < 1e-12);
    }

    #[test]
    fn fit_ratio_rejects_non_finite_and_singular() {
        let m = LateralModel::new(0.005);
        let cov = Matrix3::identity();
        let bad = Vector3::new(f64::NAN, 0.0, 0.0);
        assert!(matches!(
            m.fit_ratio(&bad, &cov),
            Err(EstimateError::NonFinite { .. })
        ));
        assert!(matches!(
            m.fit_ratio(&m.psi(1.0), &Matrix3::zeros()),
            Err(EstimateError::Singular(_))
        ));
    }
}
