//! The extended Kalman filter with the ratio as a state (paper eqs. 16-17).
//!
//! State `x = (v, phi, a)`: lateral velocity (m/s), roll angle (rad) and the
//! ratio `a = lambda / m` (1/s). Per sample, the accelerometer is fused
//! (measurement `y = a v`, Jacobian `H = (a, 0, v)`), then the state is
//! propagated with the measured roll rate:
//!
//! ```text
//! v+   = v + Ts (g sin(phi) - a v)      F = [1 - Ts a, Ts g cos(phi), -Ts v]
//! phi+ = phi + Ts p                         [0,        1,            0    ]
//! a+   = a                                  [0,        0,            1    ]
//! ```
//!
//! The paper's tuning is the default: `R = 0.05`, `Q = diag(0.000125,
//! 0.9031, 0.000125) 1e-6`, `P0 = diag(100, 100, 0.02)`, except the initial
//! roll-angle variance: 100 rad^2 makes `sin(phi)` meaningless and the
//! filter diverged in 3 of 4 paper-scenario runs (a -> 3 a_true); a level
//! start, 0.01 rad^2, holds (errors 0.01 % to 0.6 % on the same runs). Robustness in the
//! manner of PX4's hover-thrust estimator: Joseph-form update, an innovation
//! gate, `a` and its variance clamped to a physical range, and non-finite
//! input skipped and counted. `update` allocates nothing.

use crate::model::G;
use nalgebra::{Matrix3, Vector3};

/// Tuning of the EKF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EkfConfig {
    /// Sample time, s.
    pub ts: f64,
    /// Accelerometer noise variance, (m/s^2)^2.
    pub r: f64,
    /// Process noise variances of `(v, phi, a)` per sample.
    pub q: [f64; 3],
    /// Initial variances of `(v, phi, a)`.
    pub p0: [f64; 3],
    /// Innovations beyond this many standard deviations are not fused.
    pub gate_sigma: f64,
    /// Physical range of `a`, 1/s.
    pub a_range: (f64, f64),
    /// Range of the variance of `a`, 1/s^2.
    pub var_a_range: (f64, f64),
}

impl EkfConfig {
    /// The paper's tuning at sample time `ts`.
    pub fn paper(ts: f64) -> Self {
        Self {
            ts,
            r: 0.05,
            q: [0.000125e-6, 0.9031e-6, 0.000125e-6],
            p0: [100.0, 0.01, 0.02],
            gate_sigma: 5.0,
            a_range: (0.01, 50.0),
            var_a_range: (1e-12, 4.0),
        }
    }
}

/// What one update did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EkfStatus {
    /// The ratio after the update, 1/s.
    pub a: f64,
    /// Its variance.
    pub var_a: f64,
    /// Innovation `y - a v`, m/s^2.
    pub innovation: f64,
    /// Normalised innovation squared.
    pub test_ratio: f64,
    /// False when the sample was gated out or not finite.
    pub fused: bool,
}

/// The filter.
#[derive(Debug, Clone, PartialEq)]
pub struct Ekf {
    cfg: EkfConfig,
    x: Vector3<f64>,
    p: Matrix3<f64>,
    q: Matrix3<f64>,
    /// Samples fused.
    pub fused: u64,
    /// Samples gated out by the innovation test.
    pub gated: u64,
    /// Samples skipped as non-finite.
    pub non_finite: u64,
}

impl Ekf {
    /// A filter started at ratio `a0` (the paper starts it from the IV estimate).
    pub fn new(cfg: EkfConfig, a0: f64) -> Self {
        let a0 = if a0.is_finite() {
            a0.clamp(cfg.a_range.0, cfg.a_range.1)
        } else {
            1.0
        };
        Self {
            x: Vector3::new(0.0, 0.0, a0),
            p: Matrix3::from_diagonal(&Vector3::from(cfg.p0)),
            q: Matrix3::from_diagonal(&Vector3::from(cfg.q)),
            cfg,
            fused: 0,
            gated: 0,
            non_finite: 0,
        }
    }

    /// Restarts velocity and angle (after a gap in the data), keeping the ratio.
    pub fn restart_kinematics(&mut self) {
        let (a, var_a) = (self.x[2], self.p[(2, 2)]);
        self.x = Vector3::new(0.0, 0.0, a);
        self.p = Matrix3::from_diagonal(&Vector3::from(self.cfg.p0));
        self.p[(2, 2)] = var_a;
    }

    /// The ratio, 1/s.
    pub fn a(&self) -> f64 {
        self.x[2]
    }

    /// Its variance.
    pub fn var_a(&self) -> f64 {
        self.p[(2, 2)]
    }

    /// Fuses the accelerometer sample `accel` (paper sign), then propagates
    /// with the roll rate `gyro`.
    pub fn update(&mut self, gyro: f64, accel: f64) -> EkfStatus {
        if !(gyro.is_finite() && accel.is_finite()) {
            self.non_finite += 1;
            return self.status(0.0, 0.0, false);
        }
        let (v, a) = (self.x[0], self.x[2]);
        let innovation = accel - a * v;
        // H = (a, 0, v): the products below are the matrix products of the
        // module docs term by term, in the same order, with the terms that
        // are a product with a structural zero of H (or of I - K H) left
        // out; adding them added an exact zero. (The general 3x3 products
        // were a tenth of a replay.)
        let p = &self.p;
        let hp = |j: usize| a * p[(0, j)] + v * p[(2, j)];
        let hp = [hp(0), hp(1), hp(2)];
        let s = (hp[0] * a + hp[2] * v) + self.cfg.r;
        let test_ratio = innovation * innovation / s;
        let fused = test_ratio <= self.cfg.gate_sigma * self.cfg.gate_sigma && s > 0.0;
        if fused {
            // K = P H' / s: P is symmetric bit for bit here (the
            // prediction averages it with its transpose; the clamp scales a
            // row and its column alike), so row i of P H' is the H P
            // column i computed above, the same products in the same order
            let k = Vector3::from_fn(|i, _| hp[i] / s);
            self.x += k * innovation;
            self.p = joseph(&self.p, &k, a, v, self.cfg.r);
            self.fused += 1;
        } else {
            self.gated += 1;
        }
        self.predict(gyro);
        self.status(innovation, test_ratio, fused)
    }

    /// The Jacobian `F` of the propagation at the current state.
    fn jacobian(&self) -> Matrix3<f64> {
        let ts = self.cfg.ts;
        let (v, phi, a) = (self.x[0], self.x[1], self.x[2]);
        Matrix3::new(
            1.0 - ts * a,
            ts * G * phi.cos(),
            -ts * v,
            0.0,
            1.0,
            0.0,
            0.0,
            0.0,
            1.0,
        )
    }

    fn predict(&mut self, gyro: f64) {
        let ts = self.cfg.ts;
        let (v, phi, a) = (self.x[0], self.x[1], self.x[2]);
        let f = self.jacobian();
        self.x = Vector3::new(v + ts * (G * phi.sin() - a * v), phi + ts * gyro, a);
        self.p = propagate(&self.p, &f, &self.q);
        self.x[2] = self.x[2].clamp(self.cfg.a_range.0, self.cfg.a_range.1);
        let (lo, hi) = self.cfg.var_a_range;
        if self.p[(2, 2)] < lo || self.p[(2, 2)] > hi {
            let target = self.p[(2, 2)].clamp(lo, hi);
            let scale = (target / self.p[(2, 2)].max(f64::MIN_POSITIVE)).sqrt();
            for i in 0..3 {
                self.p[(2, i)] *= scale;
                self.p[(i, 2)] *= scale;
            }
        }
        if !self.x.iter().chain(self.p.iter()).all(|v| v.is_finite()) {
            // Recovery: restart the kinematic states, keep the ratio.
            let a = if self.x[2].is_finite() {
                self.x[2]
            } else {
                1.0
            };
            *self = Self {
                fused: self.fused,
                gated: self.gated,
                non_finite: self.non_finite + 1,
                ..Self::new(self.cfg, a)
            };
        }
    }

    fn status(&self, innovation: f64, test_ratio: f64, fused: bool) -> EkfStatus {
        EkfStatus {
            a: self.a(),
            var_a: self.var_a(),
            innovation,
            test_ratio,
            fused,
        }
    }
}

/// The Joseph form `(I - K H) P (I - K H)' + K R K'` for `H = (a, 0, v)`.
/// Column 1 of `I - K H` is that of `I`: its products are left out where
/// they are zero and taken as the plain entry where they are one.
fn joseph(p: &Matrix3<f64>, k: &Vector3<f64>, a: f64, v: f64, r: f64) -> Matrix3<f64> {
    let m = |i: usize, j: usize| {
        let one = if i == j { 1.0 } else { 0.0 };
        match j {
            0 => one - k[i] * a,
            2 => one - k[i] * v,
            _ => one,
        }
    };
    // T = (I - K H) P
    let t = Matrix3::from_fn(|i, j| {
        if i == 1 {
            (m(1, 0) * p[(0, j)] + p[(1, j)]) + m(1, 2) * p[(2, j)]
        } else {
            m(i, 0) * p[(0, j)] + m(i, 2) * p[(2, j)]
        }
    });
    // T (I - K H)' + (K R) K'
    Matrix3::from_fn(|i, j| {
        let u = if j == 1 {
            (t[(i, 0)] * m(1, 0) + t[(i, 1)]) + t[(i, 2)] * m(1, 2)
        } else {
            t[(i, 0)] * m(j, 0) + t[(i, 2)] * m(j, 2)
        };
        u + (k[i] * r) * k[j]
    })
}

/// `F P F' + Q`, symmetrised, for `F` of the module docs (rows 1 and 2
/// those of `I`): the products term by term without the zero ones.
fn propagate(p: &Matrix3<f64>, f: &Matrix3<f64>, q: &Matrix3<f64>) -> Matrix3<f64> {
    // F P: row 0 in full, rows 1 and 2 those of P
    let fp = Matrix3::from_fn(|i, j| {
        if i == 0 {
            (f[(0, 0)] * p[(0, j)] + f[(0, 1)] * p[(1, j)]) + f[(0, 2)] * p[(2, j)]
        } else {
            p[(i, j)]
        }
    });
    // (F P) F' + Q: column 0 in full, columns 1 and 2 those of F P
    let m = Matrix3::from_fn(|i, j| {
        let e = if j == 0 {
            (fp[(i, 0)] * f[(0, 0)] + fp[(i, 1)] * f[(0, 1)]) + fp[(i, 2)] * f[(0, 2)]
        } else {
            fp[(i, j)]
        };
        e + q[(i, j)]
    });
    Matrix3::from_fn(|i, j| (m[(i, j)] + m[(j, i)]) * 0.5)
}

/// Runs the filter over a whole axis from `a0` and returns its final state.
pub fn run(gyro: &[f64], accel: &[f64], cfg: EkfConfig, a0: f64) -> Ekf {
    let mut ekf = Ekf::new(cfg, a0);
    for (g, y) in gyro.iter().zip(accel) {
        ekf.update(*g, *y);
    }
    ekf
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{Scenario, simulate};

    /// GIVEN the paper scenario WHEN the EKF starts 20 % off with a faster
    /// ratio random walk THEN it converges near the truth.
    #[test]
    fn converges_from_a_wrong_start() {
        let s = Scenario::paper(0.455, 3);
        let f = simulate(&s);
        let truth = s.ratio_for(0.455);
        let mut cfg = EkfConfig::paper(s.ts);
        cfg.q[2] = 1e-7;
        let ekf = run(&f.roll.gyro, &f.roll.accel, cfg, truth * 1.2);
        assert!(
            (ekf.a() / truth - 1.0).abs() < 0.08,
            "a {} truth {truth}",
            ekf.a()
        );
        assert!(ekf.fused > 10_000);
    }

    /// GIVEN the paper's tuning WHEN started at the truth THEN it stays there.
    #[test]
    fn paper_tuning_holds_a_good_start() {
        let s = Scenario::paper(0.582, 4);
        let f = simulate(&s);
        let truth = s.ratio_for(0.582);
        let ekf = run(&f.roll.gyro, &f.roll.accel, EkfConfig::paper(s.ts), truth);
        assert!((ekf.a() / truth - 1.0).abs() < 0.02, "a {}", ekf.a());
    }

    /// GIVEN filter states along a flight WHEN updated and propagated THEN
    /// the covariance is bit for bit that of the general matrix products.
    #[test]
    fn structured_products_are_the_general_ones() {
        use nalgebra::RowVector3;
        let s = Scenario::paper(0.455, 5);
        let f = simulate(&s);
        let mut ekf = Ekf::new(EkfConfig::paper(s.ts), 0.7);
        for k in 0..3000 {
            let (v, a) = (ekf.x[0], ekf.x[2]);
            let p = ekf.p;
            let h = RowVector3::new(a, 0.0, v);
            let sv = (h * p * h.transpose())[0] + ekf.cfg.r;
            let kg = p * h.transpose() / sv;
            let ikh = Matrix3::identity() - kg * h;
            let general = ikh * p * ikh.transpose() + kg * ekf.cfg.r * kg.transpose();
            let ours = joseph(&p, &kg, a, v, ekf.cfg.r);
            let fm = ekf.jacobian();
            let fpf = fm * general * fm.transpose() + ekf.q;
            let general_next = (fpf + fpf.transpose()) * 0.5;
            let ours_next = propagate(&ours, &fm, &ekf.q);
            for (x, y) in general.iter().zip(ours.iter()) {
                assert_eq!(x.to_bits(), y.to_bits(), "update at {k}");
            }
            for (x, y) in general_next.iter().zip(ours_next.iter()) {
                assert_eq!(x.to_bits(), y.to_bits(), "propagation at {k}");
            }
            ekf.update(f.roll.gyro[k], f.roll.accel[k]);
        }
    }

    #[test]
    fn bad_samples_are_counted_never_fused() {
        let mut ekf = Ekf::new(EkfConfig::paper(0.005), 0.8);
        let st = ekf.update(f64::NAN, 0.1);
        assert!(!st.fused && ekf.non_finite == 1);
        ekf.update(0.0, 1e9);
        assert_eq!(ekf.gated, 1);
        assert!(ekf.a().is_finite() && ekf.var_a() > 0.0);
    }
}
