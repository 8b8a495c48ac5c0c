//! The unit and frame conversions every log format shares, each once:
//! milli-g to m/s^2, RC PWM to a stick, a set-point quaternion to roll and
//! pitch. All formats massest reads log body rates and specific force on
//! FRD body axes (x forward, y right, z down; at rest the accelerometer
//! reads -g on z), so no axis is swapped anywhere.

/// Standard gravity, m/s^2.
pub const G0: f64 = 9.80665;

/// The heaviest vehicle massest accepts, kg: the one limit of the
/// configuration's masses, the calibration command and the CLI's `--mass`
/// and `--flight` (beyond it a number is a typo, not a multicopter).
pub const MAX_MASS_KG: f64 = 100.0;

/// An RC channel's PWM (us) to a stick in [-1.5, 1.5]: -1 at `lo`, +1 at `hi`.
pub fn stick_of_pwm(pwm: f64, lo: f64, hi: f64) -> f64 {
    ((pwm - (lo + hi) / 2.0) / ((hi - lo) / 2.0)).clamp(-1.5, 1.5)
}

/// Roll and pitch (rad, ZYX Euler angles) of a unit quaternion `[w, x, y, z]`.
pub fn roll_pitch_of_quat([w, x, y, z]: [f64; 4]) -> (f64, f64) {
    (
        (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y)),
        (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin(),
    )
}

/// The unit quaternion `[w, x, y, z]` of a roll then a pitch (rad), zero
/// yaw: what [`roll_pitch_of_quat`] undoes.
pub fn quat_of_roll_pitch(roll: f64, pitch: f64) -> [f64; 4] {
    let (cr, sr) = ((roll / 2.0).cos(), (roll / 2.0).sin());
    let (cp, sp) = ((pitch / 2.0).cos(), (pitch / 2.0).sin());
    [cr * cp, sr * cp, cr * sp, -sr * sp]
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn pwm_maps_to_sticks_at_both_ends_and_centre() {
        assert_eq!(stick_of_pwm(1000.0, 1000.0, 2000.0), -1.0);
        assert_eq!(stick_of_pwm(1500.0, 1000.0, 2000.0), 0.0);
        assert_eq!(stick_of_pwm(2000.0, 1000.0, 2000.0), 1.0);
        assert_eq!(stick_of_pwm(3000.0, 1000.0, 2000.0), 1.5);
    }

    #[test]
    fn quaternion_of_a_roll_then_pitch_gives_them_back() {
        let (r, p) = (0.3f64, -0.2f64);
        let q = quat_of_roll_pitch(r, p);
        let n: f64 = q.iter().map(|v| v * v).sum();
        assert_relative_eq!(n, 1.0, epsilon = 1e-12);
        let (rr, pp) = roll_pitch_of_quat(q);
        assert_relative_eq!(rr, r, epsilon = 1e-12);
        assert_relative_eq!(pp, p, epsilon = 1e-12);
    }
}
