//! The vertical (thrust) channel of a simulated flight: the altitude the
//! vehicle holds, the motors that hold it, the battery that feeds them,
//! and what the autopilot logs of it (body-z specific force, motor
//! outputs, voltage, current). Simulated after the lateral axes, from
//! their true attitude and mass, on its own random streams, so that the
//! lateral series are the same with or without it.
//!
//! Plant (integrated over the scenario's sub-steps; `phi`, `theta` the
//! lateral simulation's true angles, `m` its true mass):
//!
//! ```text
//! m z''  = T cos(phi) cos(theta) - m g - d_z z' + m w_z
//! T      = sum_i K_i c_i,    c_i' = (c_true(x_i) - c_i) / tau_m       (motor lag)
//! K_i    = T_max,i (V / V_ref)^p_true (1 + rho) (1 - k_in z') (1 - loss_i(t))
//! P      = sum_i T_i^1.5 / (eta sqrt(2 rho_air A))                    (momentum theory)
//! ```
//!
//! `c_true` is the true curve (the reported one with the mismatch's expo
//! and voltage exponent), `T_max,i` the motor's thrust at full output with
//! the mismatch's motor-to-motor spread, `rho` the air density's offset,
//! `k_in` the inflow loss on climbs, `loss_i` a damaged propeller's share.
//! The battery ([`super::battery`]) turns `P` into voltage and current; the
//! altitude controller ([`super::altitude`]) sets the collective; the mixer
//! ([`super::motors`]) the outputs `x_i` that hold the attitude's torques
//! `tau = I (phi'', theta'', 0)` (second differences of the true angles).
//!
//! Measurements, per sample:
//!
//! ```text
//! f_z = (T - d_z z' cos(phi) cos(theta)) / m + A sin(2 pi f_r t) + H_accel(q) e
//! ```
//!
//! `f_r` the rotor frequency (`vibration_hz` at hover, as sqrt of thrust),
//! sampled at the IMU rate so that it aliases; `H_accel` the accelerometer
//! noise filter of the paper; voltage and current with white noise; the
//! outputs `x_i` as sent. The altitude controller sees the altitude and
//! climb rate with slowly varying errors (an estimator's, not white noise);
//! the climb rate it sees is logged too, behind a first-order lag of
//! [`CLIMB_LOG_LAG_S`] (a navigation filter's or a barometer's):
//!
//! ```text
//! w_log' = (z' + e_w - w_log) / CLIMB_LOG_LAG_S,   e_w: Gauss-Markov, climb_rate_sd_m_s, 0.5 s
//! ```

use super::altitude::{AltitudeController, setpoints};
use super::motors::{Geometry, MotorPlant};
use super::vertical_scenario::{VerticalMismatch, VerticalScenario};
use super::{Flight, Scenario, gauss_markov, noise};
use crate::model::G;
use crate::sample::{MAX_MOTORS, VerticalSeries};
use crate::thrust_curve::ThrustCurve;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::Serialize;

/// What the simulated vertical channel really was.
#[derive(Debug, Clone, PartialEq)]
pub struct VerticalTruth {
    /// The motors' true curve.
    pub true_curve: ThrustCurve,
    /// Each motor's true thrust at full output at `V_ref`, N.
    pub motor_max_n: Vec<f64>,
    /// Level hover at take-off: collective (reported thrust units) and mean output.
    pub hover_start: HoverPoint,
    /// Level hover at the end's mass, voltage and damage.
    pub hover_end: HoverPoint,
    /// Altitude per sample, m.
    pub altitude_m: Vec<f64>,
    /// Total thrust per sample, N.
    pub thrust_n: Vec<f64>,
    /// Collective demand per sample, reported thrust units.
    pub collective: Vec<f64>,
    /// The controller's hover estimate per sample, reported thrust units.
    pub hover_estimate: Vec<f64>,
    /// Terminal voltage per sample, V.
    pub voltage_v: Vec<f64>,
}

/// A level hover (no torque, no climb).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HoverPoint {
    /// Collective demand, reported thrust units.
    pub collective: f64,
    /// Mean motor output fraction.
    pub mean_output: f64,
}

/// Correlation times of the altitude and climb rate estimates' errors, s.
const ALTITUDE_ERROR_TAU_S: f64 = 3.0;
const CLIMB_RATE_ERROR_TAU_S: f64 = 0.5;
/// Lag of the logged climb rate behind the controller's, s.
pub const CLIMB_LOG_LAG_S: f64 = 0.15;
/// Standard air density, kg/m^3.
const AIR_DENSITY: f64 = 1.225;
/// Random streams of the vertical channel (the lateral axes use 0 to 11).
const STREAM_NOISE: u64 = 20;
const STREAM_SPREAD: u64 = 21;
const STREAM_PROFILE: u64 = 22;
const STREAM_VIBRATION: u64 = 23;

/// Zero-mean white noise of standard deviation `sd` (none for a `sd`
/// that is not positive and finite).
fn white_noise(sd: f64) -> Normal<f64> {
    let sd = if sd.is_finite() && sd > 0.0 { sd } else { 0.0 };
    Normal::new(0.0, sd).unwrap_or_else(|_| Normal::new(0.0, 0.0).expect("a zero sd is valid"))
}

/// The vehicle's motors at one instant, apart from their state.
struct Motors<'a> {
    v: &'a VerticalScenario,
    mm: VerticalMismatch,
    geometry: Geometry,
    truth: ThrustCurve,
    max_n: [f64; MAX_MOTORS],
}

impl<'a> Motors<'a> {
    fn new(s: &Scenario, v: &'a VerticalScenario) -> Self {
        let mm = s.mismatch.vertical;
        let geometry = Geometry::new(v.frame, v.arm_m, v.yaw_moment_m);
        let n = geometry.motor_count();
        let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
        rng.set_stream(STREAM_SPREAD);
        let spread = white_noise(mm.motor_spread);
        let mut max_n = [0.0; MAX_MOTORS];
        for m in max_n.iter_mut().take(n) {
            *m = v.max_thrust_n / n as f64 * (1.0 + spread.sample(&mut rng)).max(0.5);
        }
        Self {
            v,
            mm,
            geometry,
            truth: mm.true_curve(&v.curve),
            max_n,
        }
    }

    /// Each motor's thrust at full output (`K_i`), N.
    fn scales(&self, t: f64, volts: f64, vz: f64) -> [f64; MAX_MOTORS] {
        let common = self.truth.voltage_factor(volts)
            * (1.0 + self.mm.air_density_offset)
            * (1.0 - self.mm.inflow_per_m_s * vz).clamp(0.5, 1.5);
        let mut k = [0.0; MAX_MOTORS];
        for (i, ki) in k.iter_mut().enumerate().take(self.geometry.motor_count()) {
            let lost = match self.v.thrust_loss {
                Some(l) if l.motor == i && t >= l.at_s => l.fraction.clamp(0.0, 1.0),
                _ => 0.0,
            };
            *ki = self.max_n[i] * common * (1.0 - lost);
        }
        k
    }

    fn plant<'b>(&'b self, scale_n: &'b [f64; MAX_MOTORS]) -> MotorPlant<'b> {
        MotorPlant {
            geometry: &self.geometry,
            reported: &self.v.curve,
            truth: &self.truth,
            scale_n,
        }
    }

    /// Electrical power of the motors at thrusts `thrust_n`, W.
    fn power_w(&self, thrust_n: &[f64]) -> f64 {
        let rho = AIR_DENSITY * (1.0 + self.mm.air_density_offset).max(0.1);
        let area = std::f64::consts::PI * self.v.rotor_radius_m.powi(2);
        let per = (2.0 * rho * area).sqrt() * self.v.efficiency.max(1e-3);
        thrust_n.iter().map(|t| t.max(0.0).powf(1.5)).sum::<f64>() / per
    }

    /// The level hover that lifts `weight_n` with scales `k`.
    fn hover(&self, k: &[f64; MAX_MOTORS], weight_n: f64) -> (HoverPoint, [f64; MAX_MOTORS]) {
        let p = self.plant(k);
        let total = |u: f64| {
            let a = p.allocate(u, &[0.0; 3], &[0.0; 3]);
            (p.thrusts(&a.outputs).iter().sum::<f64>(), a.outputs)
        };
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if total(mid).0 < weight_n {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let u = 0.5 * (lo + hi);
        let outputs = total(u).1;
        let n = self.geometry.motor_count();
        let point = HoverPoint {
            collective: u,
            mean_output: outputs[..n].iter().sum::<f64>() / n as f64,
        };
        (point, outputs)
    }

    /// Level hover of `mass` at time `t` on a battery with `drawn_ah` drawn:
    /// the hover, its outputs and the battery's voltage (a fixed point
    /// of thrust, power and voltage).
    fn hover_on_battery(
        &self,
        t: f64,
        mass: f64,
        drawn_ah: f64,
    ) -> (HoverPoint, [f64; MAX_MOTORS], f64) {
        let bat = &self.v.battery;
        let mut volts = bat.open_circuit_v(drawn_ah);
        let mut hover = self.hover(&self.scales(t, volts, 0.0), mass * G);
        for _ in 0..4 {
            let k = self.scales(t, volts, 0.0);
            hover = self.hover(&k, mass * G);
            let p = self.plant(&k);
            volts = bat
                .terminal(drawn_ah, self.power_w(&p.thrusts(&hover.1)))
                .volts;
        }
        (hover.0, hover.1, volts)
    }
}

/// The attitude's torques at sample `k` from the true angles, N m.
fn attitude_torque(v: &VerticalScenario, f: &Flight, k: usize) -> [f64; 3] {
    let accel = |a: &[f64]| {
        if k == 0 || k + 1 >= a.len() {
            0.0
        } else {
            (a[k + 1] - 2.0 * a[k] + a[k - 1]) / (f.ts * f.ts)
        }
    };
    let pitch = f.pitch_angle.as_deref().map_or(0.0, accel);
    [
        v.inertia_kg_m2 * accel(&f.roll_angle),
        v.inertia_kg_m2 * pitch,
        0.0,
    ]
}

/// `cos(phi) cos(theta)` at sample `k`.
fn tilt(f: &Flight, k: usize) -> f64 {
    f.roll_angle[k].cos() * f.pitch_angle.as_ref().map_or(1.0, |p| p[k].cos())
}

/// Simulates the vertical channel of scenario `s` under the lateral
/// flight `lateral` (its true angles and mass): the series the autopilot
/// logs and the truth.
pub fn simulate_vertical(
    s: &Scenario,
    v: &VerticalScenario,
    lateral: &Flight,
) -> (VerticalSeries, VerticalTruth) {
    let n = lateral.true_mass.len();
    let ts = s.ts;
    let substeps = s.substeps.max(1);
    let h = ts / substeps as f64;
    let motors = Motors::new(s, v);
    let nm = motors.geometry.motor_count();
    let mm = motors.mm;

    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    rng.set_stream(STREAM_NOISE);
    let accel_noise = noise::coloured_noise(
        &mut rng,
        &noise::accel_filter(),
        s.noise_sd,
        n,
        s.noise_burn_in,
    );
    let z_err = gauss_markov(&mut rng, n, ts, v.altitude_sd_m, ALTITUDE_ERROR_TAU_S);
    let vz_err = gauss_markov(&mut rng, n, ts, v.climb_rate_sd_m_s, CLIMB_RATE_ERROR_TAU_S);
    let (dist, volt_noise, amp_noise) = (
        white_noise(v.disturbance_sd),
        white_noise(v.voltage_sd_v),
        white_noise(v.current_sd_a),
    );
    let mut profile_rng = ChaCha8Rng::seed_from_u64(s.seed);
    profile_rng.set_stream(STREAM_PROFILE);
    let sps = setpoints(&mut profile_rng, &v.profile, n, ts);
    let mut vib_rng = ChaCha8Rng::seed_from_u64(s.seed);
    vib_rng.set_stream(STREAM_VIBRATION);
    let mut phase: f64 = vib_rng.random_range(0.0..std::f64::consts::TAU);

    // start settled in a level hover at the take-off mass
    let mass0 = lateral.true_mass.first().copied().unwrap_or(s.mass);
    let (hover_start, outputs0, mut volts) = motors.hover_on_battery(0.0, mass0, 0.0);
    let mut c = motors.plant(&[0.0; MAX_MOTORS]).thrust_fractions(&outputs0);
    let mut amps = v
        .battery
        .terminal(
            0.0,
            motors.power_w(
                &motors
                    .plant(&motors.scales(0.0, volts, 0.0))
                    .thrusts(&outputs0),
            ),
        )
        .amps;
    let thrust0 = mass0 * G;
    let (mut z, mut vz, mut drawn_ah) = (v.profile.hold_m, 0.0, 0.0);
    let mut ctrl = AltitudeController::new(v.hover_guess.unwrap_or(hover_start.collective));
    let mut warm = [0.0; 3];
    let mut climb_log = 0.0;
    let climb_gain = (ts / CLIMB_LOG_LAG_S).min(1.0);
    let decay = (-h / v.motor_tau_s.max(1e-4)).exp();

    let mut series = VerticalSeries {
        motor_count: nm as u8,
        ..VerticalSeries::default()
    };
    let mut truth = VerticalTruth {
        true_curve: motors.truth,
        motor_max_n: motors.max_n[..nm].to_vec(),
        hover_start,
        hover_end: hover_start,
        altitude_m: Vec::with_capacity(n),
        thrust_n: Vec::with_capacity(n),
        collective: Vec::with_capacity(n),
        hover_estimate: Vec::with_capacity(n),
        voltage_v: Vec::with_capacity(n),
    };
    for k in 0..n {
        let t = k as f64 * ts;
        let m = lateral.true_mass[k];
        let cc = tilt(lateral, k);
        // measure
        let scale = motors.scales(t, volts, vz);
        let thrust: f64 = (0..nm).map(|i| scale[i] * c[i]).sum();
        let vibration = mm.vibration_m_s2 * phase.sin();
        series
            .specific_force
            .push((thrust - v.drag_z * vz * cc) / m + vibration + accel_noise[k]);
        series
            .voltage_v
            .push((volts + volt_noise.sample(&mut rng)) as f32);
        series
            .current_a
            .push((amps + amp_noise.sample(&mut rng)) as f32);
        truth.altitude_m.push(z);
        truth.thrust_n.push(thrust);
        truth.voltage_v.push(volts);
        climb_log += (vz + vz_err[k] - climb_log) * climb_gain;
        series.climb_m_s.push(climb_log as f32);
        // control
        let u = ctrl.update(&sps[k], z + z_err[k], vz + vz_err[k], cc, ts);
        truth.collective.push(u);
        truth.hover_estimate.push(ctrl.hover);
        let alloc = motors
            .plant(&scale)
            .allocate(u, &attitude_torque(v, lateral, k), &warm);
        warm = alloc.mix;
        series.motors.push(alloc.outputs.map(|x| x as f32));
        // integrate to the next sample
        let target = motors.plant(&scale).thrust_fractions(&alloc.outputs);
        let w = dist.sample(&mut rng);
        let mut total = thrust;
        for j in 0..substeps {
            for i in 0..nm {
                c[i] = target[i] + (c[i] - target[i]) * decay;
            }
            let k_now = motors.scales(t + j as f64 * h, volts, vz);
            let mut per = [0.0; MAX_MOTORS];
            for i in 0..nm {
                per[i] = k_now[i] * c[i];
            }
            total = per[..nm].iter().sum();
            vz += h * ((total * cc - v.drag_z * vz) / m - G + w);
            z += h * vz;
            let term = v.battery.terminal(drawn_ah, motors.power_w(&per[..nm]));
            volts = term.volts;
            amps = term.amps;
            drawn_ah += amps * h / 3600.0;
        }
        let rotor_hz = mm.vibration_hz * (total.max(0.0) / thrust0).sqrt();
        phase = (phase + std::f64::consts::TAU * rotor_hz * ts) % std::f64::consts::TAU;
    }
    let mass_end = lateral.true_mass.last().copied().unwrap_or(s.mass);
    truth.hover_end = motors.hover_on_battery(n as f64 * ts, mass_end, drawn_ah).0;
    (series, truth)
}
