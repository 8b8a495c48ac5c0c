//! The simulated vehicle of the vertical channel, and what breaks its
//! model: the airframe, motors, battery and altitude profile
//! ([`VerticalScenario`]), a damaged propeller ([`ThrustLoss`]), and the
//! physics the thrust estimator's model (or the vehicle's own parameters)
//! leaves out ([`VerticalMismatch`]). Plain data; the simulation is
//! [`super::vertical`].

use super::altitude::AltitudeProfile;
use super::battery::Battery;
use super::motors::Frame;
use crate::model::G;
use crate::thrust_curve::ThrustCurve;
use serde::{Deserialize, Serialize};

/// The longest flight of the 1.3 Ah pack, s.
const BATTERY_FLIGHT_S: f64 = 720.0;

/// A damaged propeller: one motor loses a share of its thrust for good.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ThrustLoss {
    /// When, s from the start.
    pub at_s: f64,
    /// Which motor, index from 0 (the module docs of [`super::motors`]).
    pub motor: usize,
    /// Share of its thrust lost, 0 to 1.
    pub fraction: f64,
}

/// The vertical model broken (all off by default): what a real vehicle
/// does that the thrust estimator's model, or the vehicle's parameters,
/// leave out.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct VerticalMismatch {
    /// True expo minus the reported one.
    pub expo_offset: f64,
    /// True voltage exponent minus the reported one.
    pub voltage_exponent_offset: f64,
    /// Standard deviation of the motors' thrust scales, fraction.
    pub motor_spread: f64,
    /// Air density against the standard one, fraction (-0.05: 5 % thinner).
    pub air_density_offset: f64,
    /// Thrust lost per m/s of climb (gained per m/s of descent), fraction.
    pub inflow_per_m_s: f64,
    /// Vibration amplitude on the body-z accelerometer, m/s^2.
    pub vibration_m_s2: f64,
    /// Rotor frequency at hover, Hz (aliased at the IMU rate).
    pub vibration_hz: f64,
}

impl VerticalMismatch {
    /// A realistic vehicle: the true expo 0.1 below the reported, thrust
    /// 1.5 power of voltage where the vehicle assumes 1, 3 % motor spread,
    /// air 4 % thinner, 5 % less thrust per m/s of climb, 1.5 m/s^2 of
    /// vibration at a 140 Hz rotor frequency (60 Hz aliased at 200 Hz).
    pub fn test_vehicle() -> Self {
        Self {
            expo_offset: -0.1,
            voltage_exponent_offset: 0.5,
            motor_spread: 0.03,
            air_density_offset: -0.04,
            inflow_per_m_s: 0.05,
            vibration_m_s2: 1.5,
            vibration_hz: 140.0,
        }
    }

    /// The true curve of a vehicle that reports `reported`.
    pub fn true_curve(&self, reported: &ThrustCurve) -> ThrustCurve {
        ThrustCurve {
            expo: (reported.expo + self.expo_offset).clamp(0.0, 1.0),
            voltage_exponent: reported.voltage_exponent + self.voltage_exponent_offset,
            ..*reported
        }
    }
}

/// The vertical channel of a scenario: the vehicle and its flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VerticalScenario {
    /// The airframe.
    pub frame: Frame,
    /// The curve the vehicle reports (its parameters).
    pub curve: ThrustCurve,
    /// Thrust of all motors at full output at the curve's `V_ref`, N.
    pub max_thrust_n: f64,
    /// Motor lag, s.
    pub motor_tau_s: f64,
    /// Vertical drag `d_z`, N s/m.
    pub drag_z: f64,
    /// Roll and pitch inertia, kg m^2.
    pub inertia_kg_m2: f64,
    /// Arm length, m.
    pub arm_m: f64,
    /// Reaction torque per newton of thrust, m.
    pub yaw_moment_m: f64,
    /// Propeller radius, m.
    pub rotor_radius_m: f64,
    /// Electrical power to ideal induced power (figure of merit, motor, ESC).
    pub efficiency: f64,
    /// The battery.
    pub battery: Battery,
    /// The altitude to hold.
    pub profile: AltitudeProfile,
    /// The hover estimate the controller starts from (thrust units); None:
    /// the one it learned on earlier flights at the take-off mass.
    pub hover_guess: Option<f64>,
    /// A damaged propeller.
    pub thrust_loss: Option<ThrustLoss>,
    /// Std of the vertical disturbance per sample, m/s^2.
    pub disturbance_sd: f64,
    /// Std of the measured voltage, V.
    pub voltage_sd_v: f64,
    /// Std of the measured current, A.
    pub current_sd_a: f64,
    /// Std of the altitude estimate's error, m (3 s correlation).
    pub altitude_sd_m: f64,
    /// Std of the climb rate estimate's error, m/s (0.5 s correlation).
    pub climb_rate_sd_m_s: f64,
}

impl VerticalScenario {
    /// The paper's quad of `nominal_mass` kg: thrust to weight 2.8, ArduPilot's
    /// default curve, 5-inch propellers on 0.1 m arms, the 4S pack of
    /// [`Battery::FOUR_CELL`], a 40 ms motor lag, a hold at 5 m.
    pub fn quad(nominal_mass: f64) -> Self {
        Self {
            frame: Frame::Quad,
            curve: ThrustCurve::ARDUPILOT_DEFAULT,
            max_thrust_n: 2.8 * nominal_mass * G,
            motor_tau_s: 0.04,
            drag_z: 0.05,
            inertia_kg_m2: 0.0025,
            arm_m: 0.1,
            yaw_moment_m: 0.016,
            rotor_radius_m: 0.0635,
            efficiency: 0.45,
            battery: Battery::FOUR_CELL,
            profile: AltitudeProfile::default(),
            hover_guess: None,
            thrust_loss: None,
            disturbance_sd: 0.05,
            voltage_sd_v: 0.02,
            current_sd_a: 0.05,
            altitude_sd_m: 0.02,
            climb_rate_sd_m_s: 0.02,
        }
    }

    /// The same vehicle on a pack sized for a flight of `duration_s`: the
    /// 1.3 Ah pack up to 12 minutes (about 1.5 V of sag in 10), a larger
    /// one in proportion beyond, so that a long flight ends at about the
    /// same charge rather than on an empty pack.
    pub fn with_battery_for(mut self, duration_s: f64) -> Self {
        let base = Battery::FOUR_CELL.capacity_ah;
        self.battery.capacity_ah = base * (duration_s / BATTERY_FLIGHT_S).max(1.0);
        self
    }

    /// The heaviest mass it lifts with the margin to hold attitude and
    /// altitude (60 % of its full thrust), kg.
    pub fn max_mass_kg(&self) -> f64 {
        0.6 * self.max_thrust_n / G
    }
}
