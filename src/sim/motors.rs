//! The simulated vehicle's motors: the frame, the mixer, and the attitude
//! loop's torque balance, so that the motor outputs in the log are what an
//! autopilot would send to hold attitude while the altitude controller
//! asks for a collective.
//!
//! Motor `i` of `n` sits at angle `psi_i = pi/n + 2 pi i/n` from the nose
//! towards the right (clockwise seen from above; motor 0 front right), at
//! unit position `(x_i, y_i) = (cos psi_i, sin psi_i)` on FRD axes, and
//! spins in direction `s_i = +1, -1, +1, ...`. The mixer gives each motor
//! a thrust demand in the vehicle's own (reported) thrust units:
//!
//! ```text
//! t_i = u + M_i w,   M_i = (-y_i, x_i, s_i)      u collective, w = (roll, pitch, yaw)
//! x_i = c_rep^-1(t_i)                            output fraction (the logged PWM)
//! T_i = K_i c_true(x_i)                          K_i: the motor's true thrust scale, N
//! tau = (-L sum y_i T_i,  L sum x_i T_i,  k_q sum s_i T_i)
//! ```
//!
//! The inner loop is ideal: `w` is solved (Newton's method on the three
//! torques) so that the true torques are the ones the attitude motion
//! needs, whatever the true curve and each motor's scale. A motor that
//! loses thrust (its `K_i` falls) so gets a higher output, and the others
//! adjust; the collective `u` is the altitude controller's to raise.

use crate::sample::MAX_MOTORS;
use crate::thrust_curve::ThrustCurve;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// The airframe: how many motors, in the symmetric layout of the module docs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Frame {
    /// Four motors, X layout.
    Quad,
    /// Six motors.
    Hexa,
    /// Eight motors.
    Octo,
}

impl Frame {
    /// Motors on the frame.
    pub fn motor_count(self) -> usize {
        match self {
            Self::Quad => 4,
            Self::Hexa => 6,
            Self::Octo => 8,
        }
    }

    /// The frame of `n` motors, if there is one.
    pub fn with_motors(n: usize) -> Option<Self> {
        match n {
            4 => Some(Self::Quad),
            6 => Some(Self::Hexa),
            8 => Some(Self::Octo),
            _ => None,
        }
    }
}

/// The motors' positions and spin directions, and the torque they make.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry {
    n: usize,
    x: [f64; MAX_MOTORS],
    y: [f64; MAX_MOTORS],
    spin: [f64; MAX_MOTORS],
    arm_m: f64,
    yaw_moment_m: f64,
}

impl Geometry {
    /// The layout of `frame` with arms of `arm_m` and a yaw moment of
    /// `yaw_moment_m` (reaction torque per newton of thrust, m).
    pub fn new(frame: Frame, arm_m: f64, yaw_moment_m: f64) -> Self {
        let n = frame.motor_count();
        let mut g = Self {
            n,
            x: [0.0; MAX_MOTORS],
            y: [0.0; MAX_MOTORS],
            spin: [0.0; MAX_MOTORS],
            arm_m,
            yaw_moment_m,
        };
        for i in 0..n {
            let psi = std::f64::consts::PI * (1.0 + 2.0 * i as f64) / n as f64;
            g.x[i] = psi.cos();
            g.y[i] = psi.sin();
            g.spin[i] = if i % 2 == 0 { 1.0 } else { -1.0 };
        }
        g
    }

    /// Motors.
    pub fn motor_count(&self) -> usize {
        self.n
    }

    /// Roll, pitch and yaw torque of the motors' thrusts, N m.
    pub fn torque(&self, thrust_n: &[f64; MAX_MOTORS]) -> [f64; 3] {
        let mut tau = [0.0; 3];
        for (i, t) in thrust_n.iter().enumerate().take(self.n) {
            tau[0] -= self.arm_m * self.y[i] * t;
            tau[1] += self.arm_m * self.x[i] * t;
            tau[2] += self.yaw_moment_m * self.spin[i] * t;
        }
        tau
    }

    /// The mixer's factors of motor `i`: `(-y_i, x_i, s_i)`.
    fn mix(&self, i: usize) -> [f64; 3] {
        [-self.y[i], self.x[i], self.spin[i]]
    }
}

/// The motors as the attitude loop drives them: the curve the vehicle
/// reports (to turn thrust demands into outputs), the true curve, and
/// each motor's true thrust scale at this instant.
#[derive(Debug, Clone, Copy)]
pub struct MotorPlant<'a> {
    /// The frame.
    pub geometry: &'a Geometry,
    /// The curve the vehicle believes (its parameters).
    pub reported: &'a ThrustCurve,
    /// The motors' true curve.
    pub truth: &'a ThrustCurve,
    /// Thrust of each motor at full output, N (voltage, air, damage in it).
    pub scale_n: &'a [f64; MAX_MOTORS],
}

/// What the mixer sends: the outputs and the differential it solved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocation {
    /// Output fractions, 0 to 1, the first `motor_count` used.
    pub outputs: [f64; MAX_MOTORS],
    /// The differential `w = (roll, pitch, yaw)` in thrust units.
    pub mix: [f64; 3],
}

/// Newton iterations of the torque balance, and its tolerance, N m.
const NEWTON_STEPS: usize = 8;
const TORQUE_TOL_NM: f64 = 1e-9;
/// Step of the finite-difference Jacobian, thrust units.
const JACOBIAN_STEP: f64 = 1e-6;

impl MotorPlant<'_> {
    /// Outputs for collective `u` and differential `w`.
    pub fn outputs(&self, u: f64, w: &[f64; 3]) -> [f64; MAX_MOTORS] {
        let mut x = [0.0; MAX_MOTORS];
        for (i, xi) in x.iter_mut().enumerate().take(self.geometry.n) {
            let m = self.geometry.mix(i);
            let t = u + m[0] * w[0] + m[1] * w[1] + m[2] * w[2];
            *xi = self.reported.output_for(t).clamp(0.0, 1.0);
        }
        x
    }

    /// The true thrust fraction `c_true(x_i)` of each output.
    pub fn thrust_fractions(&self, outputs: &[f64; MAX_MOTORS]) -> [f64; MAX_MOTORS] {
        let mut c = [0.0; MAX_MOTORS];
        for i in 0..self.geometry.n {
            c[i] = self.truth.thrust_fraction(outputs[i]);
        }
        c
    }

    /// Steady thrust of each motor at `outputs`, N.
    pub fn thrusts(&self, outputs: &[f64; MAX_MOTORS]) -> [f64; MAX_MOTORS] {
        let c = self.thrust_fractions(outputs);
        let mut t = [0.0; MAX_MOTORS];
        for i in 0..self.geometry.n {
            t[i] = self.scale_n[i] * c[i];
        }
        t
    }

    fn residual(&self, u: f64, w: &[f64; 3], target: &[f64; 3]) -> Vector3<f64> {
        let tau = self.geometry.torque(&self.thrusts(&self.outputs(u, w)));
        Vector3::new(tau[0] - target[0], tau[1] - target[1], tau[2] - target[2])
    }

    /// The outputs that give collective `u` and the true torques `target`
    /// (N m), Newton's method from `warm`; where the torques cannot be met
    /// (a motor saturated), the last iterate.
    pub fn allocate(&self, u: f64, target: &[f64; 3], warm: &[f64; 3]) -> Allocation {
        let mut w = *warm;
        for _ in 0..NEWTON_STEPS {
            let r = self.residual(u, &w, target);
            if r.amax() < TORQUE_TOL_NM {
                break;
            }
            let mut jac = Matrix3::zeros();
            for j in 0..3 {
                let mut wj = w;
                wj[j] += JACOBIAN_STEP;
                let col = (self.residual(u, &wj, target) - r) / JACOBIAN_STEP;
                jac.set_column(j, &col);
            }
            let Some(step) = jac.lu().solve(&(-r)) else {
                break;
            };
            if !step.iter().all(|v| v.is_finite()) {
                break;
            }
            for j in 0..3 {
                w[j] = (w[j] + step[j]).clamp(-1.0, 1.0);
            }
        }
        Allocation {
            outputs: self.outputs(u, &w),
            mix: w,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plant<'a>(g: &'a Geometry, c: &'a ThrustCurve, k: &'a [f64; MAX_MOTORS]) -> MotorPlant<'a> {
        MotorPlant {
            geometry: g,
            reported: c,
            truth: c,
            scale_n: k,
        }
    }

    #[test]
    fn a_level_hover_gives_equal_outputs() {
        let g = Geometry::new(Frame::Hexa, 0.1, 0.016);
        let c = ThrustCurve::ARDUPILOT_DEFAULT;
        let k = [3.0; MAX_MOTORS];
        let a = plant(&g, &c, &k).allocate(0.4, &[0.0; 3], &[0.0; 3]);
        for i in 0..6 {
            assert!((a.outputs[i] - c.output_for(0.4)).abs() < 1e-9, "{a:?}");
        }
        assert_eq!(a.outputs[6], 0.0);
    }

    #[test]
    fn a_weak_motor_gets_the_higher_output_and_the_torques_balance() {
        let g = Geometry::new(Frame::Quad, 0.1, 0.016);
        let c = ThrustCurve::ARDUPILOT_DEFAULT;
        let mut k = [3.0; MAX_MOTORS];
        k[2] = 1.8;
        let p = plant(&g, &c, &k);
        let a = p.allocate(0.35, &[0.0; 3], &[0.0; 3]);
        let tau = g.torque(&p.thrusts(&a.outputs));
        assert!(tau.iter().all(|t| t.abs() < 1e-8), "{tau:?}");
        let others = a.outputs[0].max(a.outputs[1]).max(a.outputs[3]);
        assert!(a.outputs[2] > others + 0.05, "{a:?}");
        // a quad holds zero torque only with equal thrusts
        let t = p.thrusts(&a.outputs);
        assert!((t[2] - t[0]).abs() < 1e-8, "{t:?}");
    }

    #[test]
    fn a_roll_torque_is_made_by_the_right_side() {
        let g = Geometry::new(Frame::Octo, 0.1, 0.016);
        let c = ThrustCurve::PX4_DEFAULT;
        let k = [2.0; MAX_MOTORS];
        let p = plant(&g, &c, &k);
        let a = p.allocate(0.5, &[0.02, 0.0, 0.0], &[0.0; 3]);
        let tau = g.torque(&p.thrusts(&a.outputs));
        assert!(
            (tau[0] - 0.02).abs() < 1e-8 && tau[1].abs() < 1e-8,
            "{tau:?}"
        );
        // a positive roll (right side down) lifts the left side (y < 0)
        assert!(a.outputs[7] > a.outputs[0], "{a:?}");
    }
}
