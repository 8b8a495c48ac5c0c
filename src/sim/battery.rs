//! The battery of the simulated vehicle: a lithium pack whose terminal
//! voltage sags over a flight, so that the thrust per motor command falls
//! as on a real vehicle.
//!
//! With `q` the charge drawn (Ah), `Q` the capacity, `n` cells, `P` the
//! electrical power of the motors and `I_0` the avionics' current:
//!
//! ```text
//! V_oc = n (v_full - s (q0 + q) / Q)     open-circuit voltage, linear in the charge
//! V    = V_oc - R I,   I = P / V + I_0   terminal voltage and current
//!  =>  V^2 - (V_oc - R I_0) V + R P = 0  the larger root
//! ```
//!
//! `q0` is the charge already drawn before take-off. At the paper quad's
//! hover (about 60 W) the default 4S 1.3 Ah pack sags about 1.5 V over ten
//! minutes: most of it the open-circuit voltage, a little the current
//! rising as the voltage falls.

use serde::{Deserialize, Serialize};

/// A battery pack (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Battery {
    /// Cells in series.
    pub cells: u8,
    /// Capacity, Ah.
    pub capacity_ah: f64,
    /// Open-circuit voltage of a full cell, V.
    pub cell_full_v: f64,
    /// Fall of a cell's open-circuit voltage over the whole capacity, V.
    pub cell_slope_v: f64,
    /// Internal resistance of the pack, ohm.
    pub resistance_ohm: f64,
    /// Current of everything but the motors, A.
    pub idle_current_a: f64,
    /// Charge already drawn at take-off, fraction of the capacity.
    pub drawn_at_start: f64,
}

impl Battery {
    /// A 4S 1.3 Ah pack (4.15 V a cell full, 0.7 V a cell over its
    /// capacity, 80 mOhm, 0.3 A of avionics), full at take-off.
    pub const FOUR_CELL: Self = Self {
        cells: 4,
        capacity_ah: 1.3,
        cell_full_v: 4.15,
        cell_slope_v: 0.7,
        resistance_ohm: 0.08,
        idle_current_a: 0.3,
        drawn_at_start: 0.0,
    };

    /// Open-circuit voltage after `drawn_ah` drawn in flight, V.
    pub fn open_circuit_v(&self, drawn_ah: f64) -> f64 {
        let used = if self.capacity_ah > 0.0 {
            self.drawn_at_start + drawn_ah / self.capacity_ah
        } else {
            0.0
        };
        f64::from(self.cells) * (self.cell_full_v - self.cell_slope_v * used)
    }

    /// Terminal voltage (V) and current (A) at motor power `power_w` after
    /// `drawn_ah` drawn. A demand beyond what the pack can give (no real
    /// root) is held at the pack's maximum power point, half its voltage.
    pub fn terminal(&self, drawn_ah: f64, power_w: f64) -> Terminal {
        let b = self.open_circuit_v(drawn_ah) - self.resistance_ohm * self.idle_current_a;
        let disc = b * b - 4.0 * self.resistance_ohm * power_w.max(0.0);
        let volts = if disc > 0.0 {
            (b + disc.sqrt()) / 2.0
        } else {
            b / 2.0
        };
        let volts = volts.max(1e-3);
        Terminal {
            volts,
            amps: power_w.max(0.0) / volts + self.idle_current_a,
        }
    }
}

/// The pack's terminal state at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Terminal {
    /// Terminal voltage, V.
    pub volts: f64,
    /// Current drawn, A.
    pub amps: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terminal_voltage_solves_the_loop_equation() {
        let b = Battery::FOUR_CELL;
        let t = b.terminal(0.2, 60.0);
        let v_oc = b.open_circuit_v(0.2);
        assert!((t.volts - (v_oc - b.resistance_ohm * t.amps)).abs() < 1e-9);
        assert!((t.amps - (60.0 / t.volts + b.idle_current_a)).abs() < 1e-12);
        assert!((v_oc - 4.0 * (4.15 - 0.7 * 0.2 / 1.3)).abs() < 1e-12);
    }

    #[test]
    fn an_impossible_demand_is_held_at_half_the_voltage() {
        let b = Battery::FOUR_CELL;
        let t = b.terminal(0.0, 1e6);
        assert!(t.volts > 0.0 && t.volts < b.open_circuit_v(0.0) / 2.0 + 1e-9);
        assert!(t.amps.is_finite());
    }
}
