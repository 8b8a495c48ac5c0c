//! The paper scenario: a closed-loop lateral flight (shared spec
//! `paper-scenario.md`, after Section IV of Ho et al.), deterministic per seed.
//!
//! Plant (per axis, integrated with RK4 over sub-steps of each sample):
//!
//! ```text
//! v'   = g sin(phi) - a v + w_v      phi' = p
//! p'   = tau                         tau' = (u_r - tau) / 0.03
//! ```
//!
//! Each sample is: measure (gyro and accelerometer with the coloured noise
//! of Table II, plus any bias), then control on the measured signals
//! (attitude from the integrated gyro, slowly corrected; velocity damping
//! from the accelerometer; cascaded P loops), then integrate. Options
//! beyond the paper: the pitch axis as an independent second axis, a
//! payload step, IMU biases, another sample rate, the drag law
//! `lambda = lambda1 (m / m_nominal)^gamma`, and [`Mismatch`]: physics the
//! estimator's model leaves out, to test its claims where the model is
//! not exact.
//!
//! The vertical (thrust) channel ([`vertical`]: altitude hold, motors,
//! battery) is simulated only when [`Scenario::vertical`] asks for it,
//! after the lateral axes and from its own random streams: the lateral
//! series of a flight are the same with it or without it.

pub mod altitude;
pub mod battery;
pub mod motors;
pub mod noise;
pub mod reference;
pub mod vertical;

use crate::model::G;
use crate::sample::AxisSeries;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
pub use reference::ReferenceShape;
pub use vertical::{ThrustLoss, VerticalMismatch, VerticalScenario, VerticalTruth};

/// A payload picked up (positive) or dropped (negative) during a flight.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PayloadStep {
    /// Time of the change, s from the start.
    pub at_s: f64,
    /// Mass change, kg.
    pub kg: f64,
}

/// Physics beyond the estimator's model (all off by default).
///
/// With them the plant is, per axis (`v` ground-relative, `w` the wind):
///
/// ```text
/// F    = lambda(m) (T / m g)^k (v - w) + c |v - w| (v - w)    (drag, N)
/// v'   = g sin(phi) - F / m + w_v,       accel = F / m
/// T / m g = (1 + z'' / g) / cos(phi)                         (thrust)
/// ```
///
/// `k` makes rotor drag grow with rotor speed within a flight (blade
/// flapping drag ~ rotor speed ~ sqrt(thrust): `k = 0.5`), the second term
/// is quadratic body drag, `w` a first-order gust process and `z''` a
/// first-order vertical acceleration process (altitude not held).
/// `vertical` breaks the thrust channel's model (module [`vertical`]); it
/// leaves the lateral axes alone.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Mismatch {
    /// Exponent `k` of rotor drag on thrust within a flight.
    pub thrust_drag_exponent: f64,
    /// Quadratic body drag `c`, N s^2/m^2.
    pub body_drag: f64,
    /// Standard deviation of the wind gusts, m/s.
    pub gust_sd: f64,
    /// Their correlation time, s.
    pub gust_tau_s: f64,
    /// Standard deviation of the vertical acceleration, m/s^2.
    pub climb_sd: f64,
    /// Its correlation time, s.
    pub climb_tau_s: f64,
    /// The vertical channel's model broken.
    #[serde(default)]
    pub vertical: VerticalMismatch,
}

impl Mismatch {
    /// The mismatch test vehicle of docs/results.md: rotor drag on
    /// sqrt(thrust), body drag of 0.05 N s^2/m^2 (a quarter of the rotor
    /// drag at 1.8 m/s), 0.1 m/s gusts over 2 s, 0.5 m/s^2 of climb and
    /// sink over 3 s. (With 0.3 m/s gusts the ratio's sd on a 90 s flight
    /// is 30 %: the estimate says so, but it is of no use.) The vertical
    /// channel's: [`VerticalMismatch::test_vehicle`].
    pub fn test_vehicle() -> Self {
        Self {
            thrust_drag_exponent: 0.5,
            body_drag: 0.05,
            gust_sd: 0.1,
            gust_tau_s: 2.0,
            climb_sd: 0.5,
            climb_tau_s: 3.0,
            vertical: VerticalMismatch::test_vehicle(),
        }
    }

    /// True when any effect is on.
    pub fn any(&self) -> bool {
        *self != Self::default()
    }

    /// True when any effect on the lateral axes is on.
    pub fn any_lateral(&self) -> bool {
        Self {
            vertical: VerticalMismatch::default(),
            ..*self
        } != Self::default()
    }
}

/// Everything that defines a simulated flight.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Sample time, s.
    pub ts: f64,
    /// Samples.
    pub n: usize,
    /// Integration sub-steps per sample.
    pub substeps: usize,
    /// Mass at the start, kg.
    pub mass: f64,
    /// Drag coefficient at `nominal_mass`, N s/m.
    pub lambda1: f64,
    /// Mass at which `lambda1` holds, kg (matters only when `gamma != 0`).
    pub nominal_mass: f64,
    /// Drag exponent (0 = the paper's constant drag).
    pub gamma: f64,
    /// Optional payload change.
    pub payload: Option<PayloadStep>,
    /// Simulate the pitch axis too.
    pub pitch: bool,
    /// Gyro bias left in the data, rad/s.
    pub gyro_bias: f64,
    /// Accelerometer bias left in the data, m/s^2.
    pub accel_bias: f64,
    /// Std of the white driving noise of Table II.
    pub noise_sd: f64,
    /// Std of the velocity disturbance per sample, m/s^2.
    pub w_v_sd: f64,
    /// Pilot reference.
    pub reference: ReferenceShape,
    /// Physics beyond the estimator's model.
    pub mismatch: Mismatch,
    /// Noise filter warm-up, samples.
    pub noise_burn_in: usize,
    /// Seed.
    pub seed: u64,
    /// The vertical (thrust) channel, simulated when set.
    pub vertical: Option<VerticalScenario>,
}

impl Scenario {
    /// The paper scenario at one mass: 200 Hz, 11000 samples, lambda1 = 0.36.
    pub fn paper(mass: f64, seed: u64) -> Self {
        Self {
            ts: 0.005,
            n: 11000,
            substeps: 5,
            mass,
            lambda1: 0.36,
            nominal_mass: 0.455,
            gamma: 0.0,
            payload: None,
            pitch: false,
            gyro_bias: 0.0,
            accel_bias: 0.0,
            noise_sd: 0.1,
            w_v_sd: 0.02,
            reference: ReferenceShape::default(),
            mismatch: Mismatch::default(),
            noise_burn_in: 2000,
            seed,
            vertical: None,
        }
    }

    /// Sets the duration, keeping the sample time.
    pub fn with_duration(mut self, seconds: f64) -> Self {
        self.n = (seconds / self.ts).round().max(1.0) as usize;
        self
    }

    /// Sets the sample rate, keeping the duration.
    pub fn with_rate(mut self, hz: f64) -> Self {
        let duration = self.n as f64 * self.ts;
        self.ts = 1.0 / hz;
        self.n = (duration * hz).round() as usize;
        self
    }

    /// Mass at time `t`, kg.
    pub fn mass_at(&self, t: f64) -> f64 {
        match self.payload {
            Some(p) if t >= p.at_s => self.mass + p.kg,
            _ => self.mass,
        }
    }

    /// The true ratio `a = lambda(m) / m` at mass `m`, 1/s.
    pub fn ratio_for(&self, m: f64) -> f64 {
        self.lambda1 * (m / self.nominal_mass).powf(self.gamma) / m
    }
}

/// A simulated flight.
#[derive(Debug, Clone, PartialEq)]
pub struct Flight {
    /// Sample time, s.
    pub ts: f64,
    /// Roll axis (gyro x, -accel y on FRD axes).
    pub roll: AxisSeries,
    /// Pitch axis (gyro y, +accel x), when simulated.
    pub pitch: Option<AxisSeries>,
    /// True ratio per sample, 1/s.
    pub true_ratio: Vec<f64>,
    /// True mass per sample, kg.
    pub true_mass: Vec<f64>,
    /// True roll angle per sample, rad.
    pub roll_angle: Vec<f64>,
    /// True pitch angle per sample, rad (when simulated).
    pub pitch_angle: Option<Vec<f64>>,
    /// The vertical (thrust) channel, when simulated.
    pub vertical: Option<crate::sample::VerticalSeries>,
}

impl Flight {
    /// The flight as the gate would pass it: one [`FlightSample`](crate::sample::FlightSample) per
    /// sample on the flight's own clock (both axes; a roll-only flight has
    /// a still pitch axis), the first starting a segment.
    pub fn samples(&self) -> Vec<crate::sample::FlightSample> {
        let axis = |a: &AxisSeries, k: usize| crate::sample::AxisSample {
            gyro: a.gyro[k],
            accel: a.accel[k],
            reference: a.reference[k],
        };
        let still = crate::sample::AxisSample {
            gyro: 0.0,
            accel: 0.0,
            reference: 0.0,
        };
        (0..self.roll.len())
            .map(|k| {
                let t = k as f64 * self.ts;
                crate::sample::FlightSample {
                    t_s: t,
                    sensor_s: t,
                    period_s: self.ts,
                    axes: [
                        axis(&self.roll, k),
                        self.pitch.as_ref().map_or(still, |p| axis(p, k)),
                    ],
                    new_segment: k == 0,
                    fill: None,
                    vertical: self.vertical.as_ref().map(|v| v.sample(k)),
                }
            })
            .collect()
    }
}

/// Gains of the attitude controller of the spec (per sample, on measured signals).
const ATTITUDE_CORRECTION_S: f64 = 1.0;
const VELOCITY_DAMPING: f64 = 0.02;
const ANGLE_GAIN: f64 = 6.0;
const RATE_GAIN: f64 = 30.0;
const MOTOR_TAU_S: f64 = 0.03;
const NOMINAL_RATIO: f64 = 0.36 / 0.455;

/// Runs the scenario.
pub fn simulate(s: &Scenario) -> Flight {
    simulate_with_truth(s).0
}

/// Runs the scenario; also the vertical channel's truth, when simulated.
/// The lateral axes first, then the vertical channel under their true
/// attitude and mass, from its own random streams.
pub fn simulate_with_truth(s: &Scenario) -> (Flight, Option<VerticalTruth>) {
    let true_mass: Vec<f64> = (0..s.n).map(|k| s.mass_at(k as f64 * s.ts)).collect();
    let true_ratio: Vec<f64> = true_mass.iter().map(|m| s.ratio_for(*m)).collect();
    let climb = climb_acceleration(s);
    let (roll, roll_angle) = simulate_axis(s, &true_ratio, &true_mass, &climb, 0);
    let (pitch, pitch_angle) = match s
        .pitch
        .then(|| simulate_axis(s, &true_ratio, &true_mass, &climb, 1))
    {
        Some((p, a)) => (Some(p), Some(a)),
        None => (None, None),
    };
    let mut flight = Flight {
        ts: s.ts,
        roll,
        pitch,
        true_ratio,
        true_mass,
        roll_angle,
        pitch_angle,
        vertical: None,
    };
    let truth = s.vertical.as_ref().map(|v| {
        let (series, truth) = vertical::simulate_vertical(s, v, &flight);
        flight.vertical = Some(series);
        truth
    });
    (flight, truth)
}

/// A first-order Gauss-Markov process per sample (zero when `sd` is 0).
fn gauss_markov(rng: &mut ChaCha8Rng, n: usize, ts: f64, sd: f64, tau_s: f64) -> Vec<f64> {
    if !(sd > 0.0 && tau_s > 0.0) {
        return vec![0.0; n];
    }
    let phi = (-ts / tau_s).exp();
    let drive = Normal::new(0.0, sd * (1.0 - phi * phi).sqrt()).expect("finite sd");
    let mut x = Normal::new(0.0, sd).expect("finite sd").sample(rng);
    (0..n)
        .map(|_| {
            x = phi * x + drive.sample(rng);
            x
        })
        .collect()
}

/// The vertical acceleration, shared by both axes (stream 7).
fn climb_acceleration(s: &Scenario) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    rng.set_stream(7);
    let m = &s.mismatch;
    gauss_markov(&mut rng, s.n, s.ts, m.climb_sd, m.climb_tau_s)
}

/// One axis with its own random stream; also its true angle.
fn simulate_axis(
    s: &Scenario,
    ratio: &[f64],
    mass: &[f64],
    climb: &[f64],
    stream: u64,
) -> (AxisSeries, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    rng.set_stream(stream);
    let n = s.n;
    let reference = reference::pilot_reference(&mut rng, &s.reference, n, s.ts);
    let n_gyro = noise::coloured_noise(
        &mut rng,
        &noise::gyro_filter(),
        s.noise_sd,
        n,
        s.noise_burn_in,
    );
    let n_acc = noise::coloured_noise(
        &mut rng,
        &noise::accel_filter(),
        s.noise_sd,
        n,
        s.noise_burn_in,
    );
    let w_dist =
        Normal::new(0.0, s.w_v_sd.max(0.0)).unwrap_or_else(|_| Normal::new(0.0, 0.0).unwrap());
    let mm = s.mismatch;
    // the gusts after the noise draws, so that a flight without them is the paper's
    let mut gust_rng = ChaCha8Rng::seed_from_u64(s.seed);
    gust_rng.set_stream(10 + stream);
    let gust = gauss_markov(&mut gust_rng, n, s.ts, mm.gust_sd, mm.gust_tau_s);

    let mut x = [0.0f64; 4]; // v, phi, p, tau
    let mut phi_hat = 0.0;
    let h = s.ts / s.substeps.max(1) as f64;
    let mut gyro = Vec::with_capacity(n);
    let mut accel = Vec::with_capacity(n);
    let mut angle = Vec::with_capacity(n);
    // specific force of the drag, m/s^2 (the paper's a v without mismatch)
    let drag = |k: usize, v: f64, phi: f64| -> f64 {
        let a = ratio[k];
        if !mm.any_lateral() {
            return a * v;
        }
        let thrust = (1.0 + climb[k] / G) / phi.cos().max(0.1);
        let rel = v - gust[k];
        a * thrust.max(0.05).powf(mm.thrust_drag_exponent) * rel
            + mm.body_drag / mass[k] * rel.abs() * rel
    };
    for k in 0..n {
        // measure
        let g_meas = x[2] + n_gyro[k] + s.gyro_bias;
        let a_meas = drag(k, x[0], x[1]) + n_acc[k] + s.accel_bias;
        gyro.push(g_meas);
        accel.push(a_meas);
        angle.push(x[1]);
        // control
        let v_hat = a_meas / NOMINAL_RATIO;
        let delta_eff = reference[k] - VELOCITY_DAMPING * v_hat;
        let p_cmd = ANGLE_GAIN * (delta_eff - phi_hat);
        let u_r = RATE_GAIN * (p_cmd - g_meas);
        phi_hat += s.ts * g_meas + (s.ts / ATTITUDE_CORRECTION_S) * (x[1] - phi_hat);
        // integrate
        let w = w_dist.sample(&mut rng);
        for _ in 0..s.substeps.max(1) {
            x = rk4(x, h, |y| {
                [
                    G * y[1].sin() - drag(k, y[0], y[1]) + w,
                    y[2],
                    y[3],
                    (u_r - y[3]) / MOTOR_TAU_S,
                ]
            });
        }
    }
    (
        AxisSeries {
            gyro,
            accel,
            reference,
        },
        angle,
    )
}

fn rk4(x: [f64; 4], h: f64, f: impl Fn(&[f64; 4]) -> [f64; 4]) -> [f64; 4] {
    let add = |a: &[f64; 4], b: &[f64; 4], c: f64| {
        [
            a[0] + c * b[0],
            a[1] + c * b[1],
            a[2] + c * b[2],
            a[3] + c * b[3],
        ]
    };
    let k1 = f(&x);
    let k2 = f(&add(&x, &k1, h / 2.0));
    let k3 = f(&add(&x, &k2, h / 2.0));
    let k4 = f(&add(&x, &k3, h));
    let mut out = x;
    for i in 0..4 {
        out[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deterministic_per_seed_and_different_across_seeds() {
        let a = simulate(&Scenario::paper(0.455, 1).with_duration(5.0));
        let b = simulate(&Scenario::paper(0.455, 1).with_duration(5.0));
        let c = simulate(&Scenario::paper(0.455, 2).with_duration(5.0));
        assert_eq!(a, b);
        assert_ne!(a.roll.accel, c.roll.accel);
    }

    #[test]
    fn paper_dimensions_and_payload_truth() {
        let mut s = Scenario::paper(0.455, 4);
        s.payload = Some(PayloadStep {
            at_s: 25.0,
            kg: 0.127,
        });
        s.pitch = true;
        let f = simulate(&s);
        assert_eq!(f.roll.len(), 11000);
        assert_eq!(f.pitch.as_ref().unwrap().len(), 11000);
        assert_eq!(f.true_mass[0], 0.455);
        assert!((f.true_mass[10999] - 0.582).abs() < 1e-12);
        assert!((f.true_ratio[0] - 0.36 / 0.455).abs() < 1e-12);
        assert_ne!(f.roll.accel, f.pitch.unwrap().accel);
    }

    #[test]
    fn closed_loop_is_stable_and_tracks_the_reference() {
        let f = simulate(&Scenario::paper(0.582, 9));
        let max_acc = f.roll.accel.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            max_acc < 3.0,
            "lateral acceleration stays bounded: {max_acc}"
        );
        let rms = (f.roll.accel.iter().map(|v| v * v).sum::<f64>() / f.roll.len() as f64).sqrt();
        assert!(rms > 0.1, "manoeuvres excite the axis: {rms}");
    }
}
