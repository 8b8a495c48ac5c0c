//! The curve's local slope `beta` and the voltage exponent `p`, learned
//! from the flight's own blocks.
//!
//! Per block `b` of regime `r` (a stretch of constant mass: the segment's
//! start, then each decided change starts one),
//!
//! ```text
//! z_b = alpha_r + beta x1_b + p x2_b + e_b,
//! z = ln f_z,   x1 = ln cbar,   x2 = ln(V / V_ref)
//! ```
//!
//! Each regime has its own intercept, so only the variation within a
//! regime teaches `beta` and `p`: climbs and descents (`f_z` and `cbar`
//! move together), the sag under load and over the battery. With the
//! within-regime centred cross products `C = sum (x - xbar_r)(x - xbar_r)'`
//! and `c = sum (x - xbar_r)(z - zbar_r)`, Gaussian priors
//! `theta = (beta, p) ~ N(mu0, diag(sb^2, sp^2))` and the blocks' long-run
//! variance `s_e^2 = s^2 (1 + rho) / (1 - rho)` (serially correlated
//! blocks teach less than as many independent ones):
//!
//! ```text
//! A     = C / s_e^2 + diag(1 / sb^2, 1 / sp^2)
//! theta = A^-1 (c / s_e^2 + diag(1 / sb^2, 1 / sp^2) mu0),   Cov theta = A^-1
//! ```
//!
//! The tracker feeds a block only once it has left the change test's
//! window, so a change not yet decided does not teach the slope (a step
//! in `cbar` at constant `f_z` would pull `beta` towards 0).

use super::noise::BlockNoise;
use crate::estimate::fuse::Gaussian;

/// One block's regressors and response.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// `ln cbar`.
    pub x1: f64,
    /// `ln(V / V_ref)`, 0 without a voltage.
    pub x2: f64,
    /// `ln f_z`.
    pub z: f64,
}

/// Running sums of one regime (raw moments about a shift, for accuracy).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Moments {
    n: f64,
    m: [f64; 3],
    c: [[f64; 3]; 3],
}

impl Moments {
    /// Adds a point (Welford's update of the means and centred products).
    pub fn add(&mut self, p: Point) {
        let v = [p.x1, p.x2, p.z];
        self.n += 1.0;
        let before = self.m;
        for (m, x) in self.m.iter_mut().zip(&v) {
            *m += (x - *m) / self.n;
        }
        // C += (v - m_old)(v - m_new)'
        for (row, (x, m0)) in self.c.iter_mut().zip(v.iter().zip(&before)) {
            for (c, (y, m1)) in row.iter_mut().zip(v.iter().zip(&self.m)) {
                *c += (x - m0) * (y - m1);
            }
        }
    }

    /// Points added.
    pub fn count(&self) -> usize {
        self.n as usize
    }

    /// The means `(x1, x2, z)`.
    pub fn mean(&self) -> Point {
        Point {
            x1: self.m[0],
            x2: self.m[1],
            z: self.m[2],
        }
    }

    fn add_centred(&mut self, other: &Moments) {
        for (row, o) in self.c.iter_mut().zip(&other.c) {
            for (c, x) in row.iter_mut().zip(o) {
                *c += x;
            }
        }
        self.n += other.n;
    }
}

/// The learned slope and exponent with their covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurveParams {
    /// The curve's local slope `beta`.
    pub beta: f64,
    /// The voltage exponent `p`.
    pub exponent: f64,
    /// Covariance of `(beta, p)`, row-major.
    pub cov: [[f64; 2]; 2],
}

impl CurveParams {
    /// `y = beta x1 + p x2 - z` of a point.
    pub fn y(&self, p: &Point) -> f64 {
        self.beta * p.x1 + self.exponent * p.x2 - p.z
    }

    /// Variance of `y(a) - y(b)` from the parameters alone: `g' Cov g`,
    /// `g = (x1_a - x1_b, x2_a - x2_b)`.
    pub fn var_of_difference(&self, a: &Point, b: &Point) -> f64 {
        let g = [a.x1 - b.x1, a.x2 - b.x2];
        let c = &self.cov;
        g[0] * g[0] * c[0][0] + 2.0 * g[0] * g[1] * c[0][1] + g[1] * g[1] * c[1][1]
    }

    /// `beta` with its variance.
    pub fn beta(&self) -> Gaussian {
        Gaussian::new(self.beta, self.cov[0][0])
    }

    /// `p` with its variance.
    pub fn voltage_exponent(&self) -> Gaussian {
        Gaussian::new(self.exponent, self.cov[1][1])
    }
}

/// The regression over the regimes (module docs).
#[derive(Debug, Clone)]
pub struct CurveFit {
    prior: [Gaussian; 2],
    closed: Moments,
    current: Moments,
}

impl CurveFit {
    /// A fit with priors on `beta` and `p`.
    pub fn new(beta: Gaussian, exponent: Gaussian) -> Self {
        Self {
            prior: [beta, exponent],
            closed: Moments::default(),
            current: Moments::default(),
        }
    }

    /// Adds a block of the current regime.
    pub fn add(&mut self, p: Point) {
        if p.x1.is_finite() && p.x2.is_finite() && p.z.is_finite() {
            self.current.add(p);
        }
    }

    /// The current regime ends (a change was decided): the next block has
    /// a new intercept.
    pub fn new_regime(&mut self) {
        let cur = std::mem::take(&mut self.current);
        self.closed.add_centred(&cur);
    }

    /// The current regime's moments (its learned blocks).
    pub fn current(&self) -> &Moments {
        &self.current
    }

    /// Blocks learned from.
    pub fn count(&self) -> usize {
        self.closed.count() + self.current.count()
    }

    /// The posterior of `(beta, p)` at the blocks' noise `noise`.
    pub fn params(&self, noise: &BlockNoise) -> CurveParams {
        let mut all = self.closed;
        all.add_centred(&self.current);
        let r = noise.rho.min(0.95);
        let s2 = (noise.sd * noise.sd * (1.0 + r) / (1.0 - r)).max(1e-12);
        let p0 = [1.0 / self.prior[0].var, 1.0 / self.prior[1].var];
        let a = [
            [all.c[0][0] / s2 + p0[0], all.c[0][1] / s2],
            [all.c[1][0] / s2, all.c[1][1] / s2 + p0[1]],
        ];
        let rhs = [
            all.c[0][2] / s2 + p0[0] * self.prior[0].mean,
            all.c[1][2] / s2 + p0[1] * self.prior[1].mean,
        ];
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        if !(det.is_finite() && det > 0.0) {
            return CurveParams {
                beta: self.prior[0].mean,
                exponent: self.prior[1].mean,
                cov: [[self.prior[0].var, 0.0], [0.0, self.prior[1].var]],
            };
        }
        let inv = [
            [a[1][1] / det, -a[0][1] / det],
            [-a[1][0] / det, a[0][0] / det],
        ];
        CurveParams {
            beta: inv[0][0] * rhs[0] + inv[0][1] * rhs[1],
            exponent: inv[1][0] * rhs[0] + inv[1][1] * rhs[1],
            cov: inv,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slope_is_learned_within_regimes_not_across_them() {
        // GIVEN z = alpha_r + 0.8 x1 + 1.4 x2, exactly, in two regimes whose
        // intercepts differ by a step (a payload) at constant x
        let mut fit = CurveFit::new(Gaussian::new(1.0, 0.04), Gaussian::new(1.0, 0.25));
        for r in 0..2 {
            let alpha = 2.0 - 0.1 * r as f64;
            for k in 0..200 {
                let x1 = -1.0 + 0.1 * (k as f64 * 0.3).sin();
                let x2 = -0.05 * (k as f64 / 200.0) + 0.01 * (k as f64 * 0.7).cos();
                fit.add(Point {
                    x1,
                    x2,
                    z: alpha + 0.8 * x1 + 1.4 * x2,
                });
            }
            fit.new_regime();
        }
        // THEN both come out, with a small variance
        let noise = BlockNoise {
            sd: 0.001,
            rho: 0.0,
        };
        let p = fit.params(&noise);
        assert!((p.beta - 0.8).abs() < 1e-3, "{p:?}");
        assert!((p.exponent - 1.4).abs() < 1e-2, "{p:?}");
        assert!(p.cov[0][0] < 1e-4);
        assert_eq!(fit.count(), 400);
    }

    #[test]
    fn without_data_the_prior_is_the_answer() {
        let fit = CurveFit::new(Gaussian::new(1.0, 0.04), Gaussian::new(1.2, 0.25));
        let p = fit.params(&BlockNoise { sd: 0.02, rho: 0.3 });
        assert!((p.beta - 1.0).abs() < 1e-12 && (p.exponent - 1.2).abs() < 1e-12);
        assert!((p.cov[1][1] - 0.25).abs() < 1e-12);
    }
}
