//! The thrust channel's simulated test vehicle: the mismatch vehicle (its
//! lateral and vertical model broken), one axis of drag excitation, the
//! vertical channel with a battery that lasts the flight.

use massest::sim::{Mismatch, Scenario, VerticalScenario};

/// The vehicle's take-off mass, kg.
pub const MASS: f64 = 0.455;

/// A 90 s flight of the vehicle with seed `seed`.
pub fn scenario(seed: u64) -> Scenario {
    let mut s = Scenario::paper(MASS, seed).with_duration(90.0);
    s.mismatch = Mismatch::test_vehicle();
    s.gamma = 0.5;
    s.vertical = Some(VerticalScenario::quad(MASS).with_battery_for(90.0));
    s
}
