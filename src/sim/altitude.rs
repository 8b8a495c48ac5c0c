//! The simulated vehicle's altitude hold: a profile to follow and the
//! controller that follows it without being told the mass.
//!
//! Profile: a hold at `hold_m`, and optionally (long flights) climbs and
//! descents of 2 to 5 m (each climb, then the descent back to the hold), each a raised cosine of
//! `MOVE_S` seconds, 20 to 40 s apart (drawn from the flight's stream):
//!
//! ```text
//! z_ref(t) = z_0 + h (1 - cos(pi s)) / 2,  s = (t - t_0) / MOVE_S in [0, 1]
//! ```
//!
//! with its rate and acceleration as feedforward (peak 0.6 to 1.6 m/s).
//!
//! Controller (as ArduPilot's position controller with MOT_HOVER_LEARN, or
//! PX4's with its hover thrust estimator), on the estimated altitude and
//! climb rate, in the vehicle's own thrust units (the reported curve's
//! thrust fraction `u`):
//!
//! ```text
//! e     = z_ref - z_hat
//! a_cmd = z_ref'' + Kp e + Ki int(e) + Kd (z_ref' - z_hat')
//! u     = h_hat (1 + a_cmd / g) / (cos(phi) cos(theta))      tilt compensation
//! h_hat += (u cos(phi) cos(theta) - h_hat) Ts / (Ts + TC)    hover learning, when |z_hat'| is small
//! ```
//!
//! The gains put the loop's three poles at `-2 rad/s` (`Kd = 6`, `Kp = 12`,
//! `Ki = 8`): a +28 % mass step sinks the vehicle about 0.2 m, recovered
//! within about 4 s. The hover learning's time constant is ArduPilot's 10 s.

use crate::model::G;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The altitude the vehicle is asked to hold.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AltitudeProfile {
    /// Altitude held at the start, m above take-off.
    pub hold_m: f64,
    /// Climbs and descents of a few metres (module docs).
    pub climbs: bool,
}

impl Default for AltitudeProfile {
    fn default() -> Self {
        Self {
            hold_m: 5.0,
            climbs: false,
        }
    }
}

/// The altitude reference at one instant.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Setpoint {
    /// Altitude, m.
    pub z: f64,
    /// Climb rate, m/s.
    pub vz: f64,
    /// Vertical acceleration, m/s^2.
    pub az: f64,
}

/// Length of one climb or descent, s.
const MOVE_S: f64 = 5.0;
/// Time before the first move and the range of the gaps between moves, s.
const FIRST_MOVE_S: f64 = 15.0;
const GAP_S: (f64, f64) = (20.0, 40.0);
/// Range of the heights of the moves, m.
const MOVE_M: (f64, f64) = (2.0, 5.0);

/// The reference at every sample of a flight of `n` samples.
pub fn setpoints<R: Rng>(rng: &mut R, p: &AltitudeProfile, n: usize, ts: f64) -> Vec<Setpoint> {
    let total = n as f64 * ts;
    // (start, signed height) of every move
    let mut moves = Vec::new();
    if p.climbs {
        let mut t0 = FIRST_MOVE_S;
        let mut climbed = 0.0;
        while t0 + MOVE_S <= total {
            // a climb of a drawn height, then the descent back to the hold
            let h = if climbed > 0.0 {
                -climbed
            } else {
                rng.random_range(MOVE_M.0..MOVE_M.1)
            };
            moves.push((t0, h));
            climbed += h;
            t0 += MOVE_S + rng.random_range(GAP_S.0..GAP_S.1);
        }
    }
    let w = std::f64::consts::PI / MOVE_S;
    (0..n)
        .map(|k| {
            let t = k as f64 * ts;
            let mut sp = Setpoint {
                z: p.hold_m,
                ..Setpoint::default()
            };
            for &(t0, h) in &moves {
                let s = t - t0;
                if s >= MOVE_S {
                    sp.z += h;
                } else if s >= 0.0 {
                    sp.z += h * (1.0 - (w * s).cos()) / 2.0;
                    sp.vz += h * w * (w * s).sin() / 2.0;
                    sp.az += h * w * w * (w * s).cos() / 2.0;
                }
            }
            sp
        })
        .collect()
}

/// Gains of the altitude loop (module docs).
const KP: f64 = 12.0;
const KI: f64 = 8.0;
const KD: f64 = 6.0;
/// The integrator's authority, m/s^2.
const INTEGRAL_LIMIT: f64 = 0.6 * G;
/// Hover learning: time constant (s) and the climb rate below which it learns (m/s).
const HOVER_TC_S: f64 = 10.0;
const HOVER_LEARN_MAX_RATE: f64 = 0.5;
/// The collective's range, thrust units.
const COLLECTIVE_MIN: f64 = 0.02;
const COLLECTIVE_MAX: f64 = 1.0;

/// The altitude controller's state (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AltitudeController {
    /// Learned hover thrust `h_hat`, thrust units.
    pub hover: f64,
    /// Integral of the altitude error, m s.
    pub integral: f64,
}

impl AltitudeController {
    /// Starts from a hover estimate (the vehicle's stored one) and no integral.
    pub fn new(hover: f64) -> Self {
        Self {
            hover,
            integral: 0.0,
        }
    }

    /// One step on the estimated altitude `z_hat` and climb rate `vz_hat`
    /// at tilt cosine `tilt` (`cos(phi) cos(theta)`): the collective `u`.
    pub fn update(&mut self, sp: &Setpoint, z_hat: f64, vz_hat: f64, tilt: f64, ts: f64) -> f64 {
        let e = sp.z - z_hat;
        let tilt = tilt.max(0.5);
        let a_fb = KP * e + KD * (sp.vz - vz_hat);
        let raw = |integral: f64| {
            let a_cmd = sp.az + a_fb + KI * integral;
            self.hover * (1.0 + a_cmd / G) / tilt
        };
        let candidate = (self.integral + e * ts).clamp(-INTEGRAL_LIMIT / KI, INTEGRAL_LIMIT / KI);
        let u_new = raw(candidate);
        // conditional integration: no wind-up against a saturated collective
        let saturated = (u_new > COLLECTIVE_MAX && e > 0.0) || (u_new < COLLECTIVE_MIN && e < 0.0);
        if !saturated {
            self.integral = candidate;
        }
        let u = raw(self.integral).clamp(COLLECTIVE_MIN, COLLECTIVE_MAX);
        if vz_hat.abs() < HOVER_LEARN_MAX_RATE && sp.vz.abs() < HOVER_LEARN_MAX_RATE {
            self.hover += (u * tilt - self.hover) * ts / (ts + HOVER_TC_S);
        }
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_profile_holds_or_moves_smoothly_by_a_few_metres() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let hold = setpoints(&mut rng, &AltitudeProfile::default(), 2000, 0.05);
        assert!(hold.iter().all(|s| s.z == 5.0 && s.vz == 0.0));
        let p = AltitudeProfile {
            climbs: true,
            ..AltitudeProfile::default()
        };
        let sp = setpoints(&mut rng, &p, 12000, 0.05);
        let top = sp.iter().map(|s| s.z).fold(f64::MIN, f64::max);
        assert!((7.0..=10.0).contains(&top), "{top}");
        let low = sp.iter().map(|s| s.z).fold(f64::MAX, f64::min);
        assert!(low >= 5.0 - 1e-9, "descents return to the hold: {low}");
        // the rate is the altitude's derivative
        for k in 1..sp.len() {
            let d = (sp[k].z - sp[k - 1].z) / 0.05;
            assert!((d - (sp[k].vz + sp[k - 1].vz) / 2.0).abs() < 0.02, "{k}");
        }
    }

    #[test]
    fn the_controller_asks_for_more_thrust_below_the_reference() {
        let mut c = AltitudeController::new(0.4);
        let sp = Setpoint {
            z: 5.0,
            ..Setpoint::default()
        };
        let level = c.update(&sp, 5.0, 0.0, 1.0, 0.005);
        assert!((level - 0.4).abs() < 1e-12);
        let low = c.update(&sp, 4.9, 0.0, 1.0, 0.005);
        assert!(low > level);
        let tilted = AltitudeController::new(0.4).update(&sp, 5.0, 0.0, 0.9, 0.005);
        assert!((tilted - 0.4 / 0.9).abs() < 1e-12);
    }
}
