//! Navigation targets to the tilt reference the IV takes.
//!
//! Where the position controller flies (loiter, position hold, auto,
//! guided, RTL, offboard) the sticks are idle and the attitude set point is
//! the controller's output, fed back from the estimated velocity (so from
//! the accelerometer whose noise the IV must not see). The exogenous signal
//! there is the navigation target: the trajectory the waypoint or loiter
//! planner hands the position controller. It enters the attitude loop as
//! the tilt its acceleration asks for. With the target acceleration
//! `(a_N, a_E)` in the north-east frame and the heading `psi`, the body
//! components are
//!
//! ```text
//! a_fwd   =  a_N cos(psi) + a_E sin(psi)
//! a_right = -a_N sin(psi) + a_E cos(psi)
//! roll_ref  = atan(a_right / g)
//! pitch_ref = atan(-a_fwd / g)        (FRD: nose down to go forward)
//! ```
//!
//! so it rides the attitude family's path (radians). A log that has the
//! target position or velocity only gives the acceleration by differences
//! over the records' own times: `a_k = (v_k - v_{k-1}) / (t_k - t_{k-1})`,
//! and `v` from the position the same way.
//!
//! Pure: values in, a reference out; the decoders of each format feed it.

use crate::units::G0;

/// What a navigation-target record carries, north and east.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TargetQuantity {
    /// Target position, m.
    Position,
    /// Target velocity, m/s.
    Velocity,
    /// Target acceleration, m/s^2.
    Acceleration,
}

/// The latest heading and target, to the tilt reference.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NavTilt {
    yaw_rad: Option<f64>,
    /// The last position target and its time (s), for a velocity.
    last_pos: Option<(f64, [f64; 2])>,
    /// The last velocity target and its time (s), for an acceleration.
    last_vel: Option<(f64, [f64; 2])>,
}

impl NavTilt {
    /// A converter without heading or target yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// The vehicle's heading, rad (clockwise from north).
    pub fn set_yaw(&mut self, yaw_rad: f64) {
        if yaw_rad.is_finite() {
            self.yaw_rad = Some(yaw_rad);
        }
    }

    /// Forgets the targets (a mode change: the next target starts afresh,
    /// never differenced against the last mode's).
    pub fn reset(&mut self) {
        self.last_pos = None;
        self.last_vel = None;
    }

    /// A target of `q` at `t_s` (north, east): the (roll, pitch) tilt
    /// reference, rad, once a heading and enough records are known; None
    /// while not (or for a non-finite or time-reversed record).
    pub fn target(&mut self, t_s: f64, q: TargetQuantity, ne: [f64; 2]) -> Option<(f64, f64)> {
        if !ne.iter().all(|v| v.is_finite()) || !t_s.is_finite() {
            return None;
        }
        let acc = match q {
            TargetQuantity::Acceleration => Some(ne),
            TargetQuantity::Velocity => self.velocity(t_s, ne),
            TargetQuantity::Position => {
                let (t_mid, v) = difference(&mut self.last_pos, t_s, ne)?;
                self.velocity(t_mid, v)
            }
        }?;
        self.tilt(acc)
    }

    fn velocity(&mut self, t_s: f64, v: [f64; 2]) -> Option<[f64; 2]> {
        difference(&mut self.last_vel, t_s, v).map(|(_, a)| a)
    }

    /// The tilt an acceleration asks for at the current heading.
    pub fn tilt(&self, acc: [f64; 2]) -> Option<(f64, f64)> {
        let psi = self.yaw_rad?;
        let (s, c) = psi.sin_cos();
        let fwd = acc[0] * c + acc[1] * s;
        let right = -acc[0] * s + acc[1] * c;
        Some(((right / G0).atan(), (-fwd / G0).atan()))
    }
}

/// The difference quotient of `x` against the last value, which it
/// replaces, at the middle of the two times (so that a second difference
/// is centred); None for the first value or a non-increasing time.
fn difference(
    last: &mut Option<(f64, [f64; 2])>,
    t_s: f64,
    x: [f64; 2],
) -> Option<(f64, [f64; 2])> {
    let prev = last.replace((t_s, x));
    let (t0, x0) = prev?;
    let dt = t_s - t0;
    if dt <= 0.0 {
        *last = prev;
        return None;
    }
    Some((0.5 * (t0 + t_s), [(x[0] - x0[0]) / dt, (x[1] - x0[1]) / dt]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_northward_acceleration_facing_east_is_a_roll_to_the_left() {
        let mut n = NavTilt::new();
        assert_eq!(
            n.target(0.0, TargetQuantity::Acceleration, [1.0, 0.0]),
            None
        );
        n.set_yaw(std::f64::consts::FRAC_PI_2);
        let (roll, pitch) = n
            .target(0.0, TargetQuantity::Acceleration, [1.0, 0.0])
            .unwrap();
        assert!((roll + (1.0 / G0).atan()).abs() < 1e-12, "{roll}");
        assert!(pitch.abs() < 1e-12, "{pitch}");
        // facing north, the same acceleration is a pitch nose down
        n.set_yaw(0.0);
        let (roll, pitch) = n
            .target(0.0, TargetQuantity::Acceleration, [1.0, 0.0])
            .unwrap();
        assert!(roll.abs() < 1e-12 && (pitch + (1.0 / G0).atan()).abs() < 1e-12);
    }

    #[test]
    fn a_position_target_is_differenced_twice_over_its_own_times() {
        let mut n = NavTilt::new();
        n.set_yaw(0.0);
        // x = t^2 north: a = 2 m/s^2
        let p = |t: f64| [t * t, 0.0];
        assert_eq!(n.target(0.0, TargetQuantity::Position, p(0.0)), None);
        assert_eq!(n.target(0.1, TargetQuantity::Position, p(0.1)), None);
        let (_, pitch) = n.target(0.3, TargetQuantity::Position, p(0.3)).unwrap();
        // velocities 0.1 at 0.05 s and 0.4 at 0.2 s: 2 m/s^2, exact for a
        // parabola since the differences are centred
        assert!((pitch + (2.0 / G0).atan()).abs() < 1e-9, "{pitch}");
        // a repeated time gives nothing and keeps the last value
        assert_eq!(n.target(0.3, TargetQuantity::Position, p(0.3)), None);
        n.reset();
        assert_eq!(n.target(0.4, TargetQuantity::Position, p(0.4)), None);
    }
}
