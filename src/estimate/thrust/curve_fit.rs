//! The curve's local slope `beta` and the voltage exponent `p`, learned
//! from the flight's own blocks.
//!
//! Per block `b` of regime `r` (a stretch of constant mass: the segment's
//! start, then each decided change starts one),
//!
//! ```text
//! z_b = alpha_r + beta x1_b + p x2_b + k x3_b + e_b,
//! z = ln f_z,   x1 = ln cbar,   x2 = ln(V / V_ref),   x3 = w_b
//! ```
//!
//! with `w` the climb rate (m/s): the autopilot's own (its navigation
//! filter's: CTUN `CRt`, vehicle_local_position `vz`, LOCAL_POSITION_NED)
//! where the block has it, else one from the specific force alone, a leaky
//! integral of the blocks' vertical acceleration about the segment's mean
//! specific force `f_ref` (which takes out the accelerometer's scale and
//! the tilt's `1 / cos`):
//!
//! ```text
//! w_b = exp(-block_s / tau) w_(b-1) + (f_z,b - f_ref) block_s,   tau = CLIMB_TAU_S
//! ```
//!
//! The integral leaks a sustained climb away within seconds and drifts
//! with the accelerometer's bias; the measured rate does neither (on the
//! simulator's climbs the track's z rms 0.46 against 1.45 with the
//! integral, docs/thrust.md). `k` is the inflow's loss of thrust per m/s
//! of climb (momentum theory: `-V_c / (2 v_h)` at a fixed rotor speed, a
//! few % per m/s on a small vehicle), prior `0 +- 0.05`; linear in `w`
//! because on the real flights a separate descent coefficient or a `|w|`
//! term fits the residual no better (descents beyond 2 m/s, where it is
//! not linear, are left out by [`super::phase`]).
//!
//! Each regime has its own intercept, so only the variation within a
//! regime teaches `beta` and `p`. The two are learned from different time
//! scales, because the loop is closed: the altitude controller answers a
//! slow vertical disturbance (a gust, measured in `f_z`) by moving the
//! command until `f_z` is back at `g`, so over seconds `cbar` moves while
//! `f_z` does not, and a levels regression pulls `beta` towards 0
//! (measured: 0.2 to 0.3 on hover without climbs, true 0.84).
//!
//! - `beta` from the differences of consecutive blocks of a regime
//!   (`D = x_b - x_(b-1)`) where the command moved by more than
//!   [`MIN_STEP`] in `ln cbar`: the command's steps on a climb's start and
//!   end move `f_z` at once, inflow (a speed) barely moves over half a
//!   second, and the controller's small answers to gusts (which move the
//!   command without `f_z`, 1 to 2 %) are left out; selecting on the
//!   regressor leaves the slope unbiased. Without such steps (a hover) the
//!   prior stays. `Dz - p Dx2 = beta Dx1 + De`, `Var De = 2 s^2 (1 - rho)`.
//! - `p` and `k` from the levels given `beta`:
//!   `z - beta x1 = alpha_r + p x2 + k x3 + e`, the battery's slow sag
//!   over the flight and the climbs, with the blocks' long-run variance
//!   `s_e^2 = s^2 (1 + rho) / (1 - rho)` (correlated blocks teach less
//!   than as many independent ones).
//!
//! Each is a scalar Gaussian update on its prior (`beta ~ N(1, sb^2)`,
//! `p ~ N(p0, sp^2)`):
//!
//! ```text
//! beta = (sum Dx1 (Dz - p Dx2) / Var De + 1 / sb^2) / (sum Dx1^2 / Var De + 1 / sb^2)
//! p    = (sum (x2 - x2bar_r)(u - k x3 - ubar_r) / s_e^2 + p0 / sp^2) / (sum (x2 - x2bar_r)^2 / s_e^2 + 1 / sp^2)
//! ```
//!
//! (`u = z - beta x1`; `k` alike with `x3` for `x2`), iterated three
//! times; their covariance is taken as diagonal. The tracker feeds a block only once it has left the change
//! test's window, so a change not yet decided teaches nothing (a step in
//! `cbar` at constant `f_z` would pull `beta` towards 0).

use super::noise::BlockNoise;
use crate::estimate::fuse::Gaussian;
use serde::{Deserialize, Serialize};

/// Smallest step of `ln cbar` between consecutive blocks that teaches the
/// slope (module docs): 4 %, twice the controller's answers to gusts.
pub const MIN_STEP: f64 = 0.04;
/// Leak time constant of the climb rate from the specific force, s.
pub const CLIMB_TAU_S: f64 = 3.0;
/// Prior sd of the inflow's loss per m/s of climb.
pub const INFLOW_PRIOR_SD: f64 = 0.05;

/// One block's regressors and response.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// `ln cbar`.
    pub x1: f64,
    /// `ln(V / V_ref)`, 0 without a voltage.
    pub x2: f64,
    /// The climb rate, m/s: measured where the block has one, else from
    /// the specific force (module docs).
    pub x3: f64,
    /// `ln f_z`.
    pub z: f64,
}

impl Point {
    fn array(&self) -> [f64; 4] {
        [self.x1, self.x2, self.x3, self.z]
    }

    fn is_finite(&self) -> bool {
        self.array().iter().all(|v| v.is_finite())
    }
}

/// Means and centred cross products of one regime's points (Welford).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Moments {
    n: f64,
    m: [f64; 4],
    c: [[f64; 4]; 4],
}

impl Moments {
    /// Adds a point.
    pub fn add(&mut self, p: Point) {
        let v = p.array();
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

    /// The mean point.
    pub fn mean(&self) -> Point {
        Point {
            x1: self.m[0],
            x2: self.m[1],
            x3: self.m[2],
            z: self.m[3],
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

/// The learned slope, voltage exponent and inflow, with their variances.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurveParams {
    /// The curve's local slope `beta`.
    pub beta: f64,
    /// The voltage exponent `p`.
    pub exponent: f64,
    /// The inflow's `k`, per m/s of climb.
    pub inflow: f64,
    /// Variances of `(beta, p, k)` (taken as independent).
    pub var: [f64; 3],
}

impl CurveParams {
    /// `y = beta x1 + p x2 + k x3 - z` of a point.
    pub fn y(&self, p: &Point) -> f64 {
        self.beta * p.x1 + self.exponent * p.x2 + self.inflow * p.x3 - p.z
    }

    /// Variance of `y(a) - y(b)` from the parameters alone: `sum g_i^2 var_i`,
    /// `g = a - b` in the regressors.
    pub fn var_of_difference(&self, a: &Point, b: &Point) -> f64 {
        let g = [a.x1 - b.x1, a.x2 - b.x2, a.x3 - b.x3];
        g.iter().zip(&self.var).map(|(g, v)| g * g * v).sum()
    }

    /// `beta` with its variance.
    pub fn beta(&self) -> Gaussian {
        Gaussian::new(self.beta, self.var[0])
    }

    /// `p` with its variance.
    pub fn voltage_exponent(&self) -> Gaussian {
        Gaussian::new(self.exponent, self.var[1])
    }
}

/// The regression over the regimes (module docs).
#[derive(Debug, Clone)]
pub struct CurveFit {
    prior: [Gaussian; 3],
    closed: Moments,
    current: Moments,
    /// Sums of products of the differences `(Dx1, Dx2, Dx3, Dz)`.
    diff: [[f64; 4]; 4],
    last: Option<Point>,
}

impl CurveFit {
    /// A fit with priors on `beta` and `p` (and the inflow's, 0 +- [`INFLOW_PRIOR_SD`]).
    pub fn new(beta: Gaussian, exponent: Gaussian) -> Self {
        Self {
            prior: [beta, exponent, Gaussian::new(0.0, INFLOW_PRIOR_SD.powi(2))],
            closed: Moments::default(),
            current: Moments::default(),
            diff: [[0.0; 4]; 4],
            last: None,
        }
    }

    /// The fit with another prior of the inflow's `k`.
    pub fn with_inflow_prior(mut self, k: Gaussian) -> Self {
        self.prior[2] = k;
        self
    }

    /// Adds the next block of the current regime (consecutive to the last).
    pub fn add(&mut self, p: Point) {
        if !p.is_finite() {
            self.last = None;
            return;
        }
        self.current.add(p);
        if let Some(l) = self.last.replace(p) {
            let (a, b) = (p.array(), l.array());
            let d: Vec<f64> = a.iter().zip(&b).map(|(a, b)| a - b).collect();
            if d[0].abs() < MIN_STEP {
                return;
            }
            for (row, a) in self.diff.iter_mut().zip(&d) {
                for (c, b) in row.iter_mut().zip(&d) {
                    *c += a * b;
                }
            }
        }
    }

    /// The next block is not consecutive to the last (a gap).
    pub fn break_chain(&mut self) {
        self.last = None;
    }

    /// The current regime ends (a change was decided): the next block has
    /// a new intercept.
    pub fn new_regime(&mut self) {
        let cur = std::mem::take(&mut self.current);
        self.closed.add_centred(&cur);
        self.last = None;
    }

    /// The current regime's moments (its learned blocks).
    pub fn current(&self) -> &Moments {
        &self.current
    }

    /// Blocks learned from.
    pub fn count(&self) -> usize {
        self.closed.count() + self.current.count()
    }

    /// The posterior of `(beta, p, k)` at the blocks' noise `noise` (module docs).
    pub fn params(&self, noise: &BlockNoise) -> CurveParams {
        let mut lv = self.closed;
        lv.add_centred(&self.current);
        let (c, d) = (&lv.c, &self.diff);
        let r = noise.rho.min(0.95);
        let s2 = noise.sd * noise.sd;
        let var_d = (2.0 * s2 * (1.0 - r)).max(1e-12);
        let var_e = (s2 * (1.0 + r) / (1.0 - r)).max(1e-12);
        let pr = &self.prior;
        let info = [
            d[0][0] / var_d + 1.0 / pr[0].var,
            c[1][1] / var_e + 1.0 / pr[1].var,
            c[2][2] / var_e + 1.0 / pr[2].var,
        ];
        let mut t = [pr[0].mean, pr[1].mean, pr[2].mean];
        for _ in 0..3 {
            t[0] = ((d[0][3] - t[1] * d[0][1] - t[2] * d[0][2]) / var_d + pr[0].mean / pr[0].var)
                / info[0];
            t[1] = ((c[1][3] - t[0] * c[0][1] - t[2] * c[1][2]) / var_e + pr[1].mean / pr[1].var)
                / info[1];
            t[2] = ((c[2][3] - t[0] * c[0][2] - t[1] * c[1][2]) / var_e + pr[2].mean / pr[2].var)
                / info[2];
        }
        if !t.iter().all(|v| v.is_finite()) {
            return CurveParams {
                beta: pr[0].mean,
                exponent: pr[1].mean,
                inflow: pr[2].mean,
                var: [pr[0].var, pr[1].var, pr[2].var],
            };
        }
        CurveParams {
            beta: t[0],
            exponent: t[1],
            inflow: t[2],
            var: [1.0 / info[0], 1.0 / info[1], 1.0 / info[2]],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slope_is_learned_within_regimes_not_across_them() {
        // GIVEN z = alpha_r + 0.8 x1 + 1.4 x2 - 0.03 x3, exactly, in two regimes whose
        // intercepts differ by a step (a payload) at constant x
        let mut fit = CurveFit::new(Gaussian::new(1.0, 0.04), Gaussian::new(1.0, 0.25));
        for r in 0..2 {
            let alpha = 2.0 - 0.1 * r as f64;
            for k in 0..200 {
                let x1 = -1.0 + 0.1 * (k as f64 * 1.3).sin();
                let x2 = -0.05 * (k as f64 / 200.0) + 0.01 * (k as f64 * 0.7).cos();
                let x3 = (k as f64 * 0.11).sin();
                fit.add(Point {
                    x1,
                    x2,
                    x3,
                    z: alpha + 0.8 * x1 + 1.4 * x2 - 0.03 * x3,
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
        assert!((p.inflow + 0.03).abs() < 1e-3, "{p:?}");
        assert!(p.var[0] < 1e-4);
        assert_eq!(fit.count(), 400);
    }

    #[test]
    fn without_data_the_prior_is_the_answer() {
        let fit = CurveFit::new(Gaussian::new(1.0, 0.04), Gaussian::new(1.2, 0.25));
        let p = fit.params(&BlockNoise { sd: 0.02, rho: 0.3 });
        assert!((p.beta - 1.0).abs() < 1e-12 && (p.exponent - 1.2).abs() < 1e-12);
        assert!((p.var[1] - 0.25).abs() < 1e-12);
    }
}
