//! Which signal is exogenous in a flight mode: the sticks where they
//! command the attitude, the navigation targets where the position
//! controller flies. `input.reference_source = "auto"` picks the reference
//! by this table; a change of it splits the segment, so no estimate mixes
//! two references.
//!
//! | autopilot | sticks | navigation targets |
//! | --- | --- | --- |
//! | ArduCopter (DataFlash MODE, HEARTBEAT custom_mode) | STABILIZE 0, ACRO 1, ALT_HOLD 2, DRIFT 11, SPORT 13, FLIP 14, AUTOTUNE 15, POSHOLD 16, SYSTEMID 25, TURTLE 28 | AUTO 3, GUIDED 4, LOITER 5, RTL 6, CIRCLE 7, LAND 9, BRAKE 17, THROW 18, AVOID_ADSB 19, SMART_RTL 21, FLOWHOLD 22, FOLLOW 23, ZIGZAG 24, AUTO_RTL 27 |
//! | PX4 (ULog vehicle_status.nav_state) | MANUAL 0, ALTCTL 1, ACRO 10, STAB 15 | POSCTL 2, AUTO_MISSION 3, AUTO_LOITER 4, AUTO_RTL 5, DESCEND 12, OFFBOARD 14, AUTO_TAKEOFF 17, AUTO_LAND 18, FOLLOW_TARGET 19, PRECLAND 20, ORBIT 21, VTOL_TAKEOFF 22 |
//! | PX4 (HEARTBEAT custom_mode main mode, bits 16-23) | MANUAL 1, ALTCTL 2, ACRO 5, STABILIZED 7, RATTITUDE 8 | POSCTL 3, AUTO 4, OFFBOARD 6 |
//!
//! ArduCopter's POSHOLD is a stick mode: while the pilot moves a stick it
//! flies the stick as a lean angle, as ALT_HOLD does, and holds position
//! only with the sticks centred, when there is nothing to estimate from
//! (on the Quiver's POSHOLD flights the navigation targets lost the pitch
//! estimate the sticks give: 27 % became 232 %, docs/real-flights.md).
//!
//! Any other mode (GUIDED_NOGPS, where a companion sends attitudes;
//! termination; a number this table does not know) has neither: no
//! reference, so its samples wait (counted `no_reference`), never
//! estimated against a signal that does not drive them.

/// The exogenous signal of a flight mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModeReference {
    /// The pilot's sticks command the attitude.
    Sticks,
    /// The position controller flies to navigation targets.
    Navigation,
    /// Neither is the exogenous signal.
    Neither,
}

/// The reference a decoder passes on under `auto`: the last mode's
/// signal (the sticks before any mode is known, as in a simulated log).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ModeSelect {
    current: Option<ModeReference>,
}

impl ModeSelect {
    /// A mode seen: its signal where it differs from the last mode's
    /// (the decoder's cue to split the segment), else None.
    pub fn mode(&mut self, m: ModeReference) -> Option<ModeReference> {
        (self.current.replace(m) != Some(m)).then_some(m)
    }

    /// Whether a reference passes: every one when not `by_mode`; under
    /// `auto` a navigation target (`nav`) in a navigation mode, a stick
    /// otherwise in a stick mode or before any mode.
    pub fn passes(&self, by_mode: bool, nav: bool) -> bool {
        !by_mode
            || match self.current.unwrap_or(ModeReference::Sticks) {
                ModeReference::Sticks => !nav,
                ModeReference::Navigation => nav,
                ModeReference::Neither => false,
            }
    }
}

/// An ArduCopter mode number.
pub fn arducopter(mode: i64) -> ModeReference {
    match mode {
        0 | 1 | 2 | 11 | 13..=16 | 25 | 28 => ModeReference::Sticks,
        3..=7 | 9 | 17..=19 | 21..=24 | 27 => ModeReference::Navigation,
        _ => ModeReference::Neither,
    }
}

/// A PX4 `vehicle_status.nav_state`.
pub fn px4_nav_state(state: i64) -> ModeReference {
    match state {
        0 | 1 | 10 | 15 => ModeReference::Sticks,
        2..=5 | 12 | 14 | 17..=22 => ModeReference::Navigation,
        _ => ModeReference::Neither,
    }
}

/// A PX4 HEARTBEAT `custom_mode` (main mode in bits 16 to 23).
pub fn px4_custom_mode(custom_mode: u32) -> ModeReference {
    match (custom_mode >> 16) & 0xff {
        1 | 2 | 5 | 7 | 8 => ModeReference::Sticks,
        3 | 4 | 6 => ModeReference::Navigation,
        _ => ModeReference::Neither,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_modes_of_the_real_flights_read_as_their_pilots_flew_them() {
        // STABILIZE, ALT_HOLD, SPORT, ACRO, POSHOLD: sticks; LOITER, AUTO,
        // GUIDED, RTL, LAND: the position controller
        for m in [0, 2, 13, 1, 16] {
            assert_eq!(arducopter(m), ModeReference::Sticks, "{m}");
        }
        for m in [5, 3, 4, 6, 9] {
            assert_eq!(arducopter(m), ModeReference::Navigation, "{m}");
        }
        assert_eq!(arducopter(20), ModeReference::Neither);
        assert_eq!(arducopter(-1), ModeReference::Neither);
        // PX4 STAB, ALTCTL / OFFBOARD, AUTO_MISSION, AUTO_LOITER
        assert_eq!(px4_nav_state(15), ModeReference::Sticks);
        assert_eq!(px4_nav_state(1), ModeReference::Sticks);
        assert_eq!(px4_nav_state(14), ModeReference::Navigation);
        assert_eq!(px4_nav_state(3), ModeReference::Navigation);
        assert_eq!(px4_nav_state(13), ModeReference::Neither);
        // PX4 heartbeat: AUTO.MISSION (main 4, sub 4), STABILIZED (7)
        assert_eq!(
            px4_custom_mode(4 << 24 | 4 << 16),
            ModeReference::Navigation
        );
        assert_eq!(px4_custom_mode(7 << 16), ModeReference::Sticks);
        assert_eq!(px4_custom_mode(0), ModeReference::Neither);
    }

    #[test]
    fn auto_passes_the_sticks_until_a_navigation_mode_and_splits_on_a_change() {
        let mut m = ModeSelect::default();
        assert!(m.passes(true, false) && !m.passes(true, true));
        assert!(m.passes(false, true), "a forced family passes always");
        assert_eq!(m.mode(ModeReference::Sticks), Some(ModeReference::Sticks));
        assert_eq!(
            m.mode(ModeReference::Sticks),
            None,
            "the same signal: no split"
        );
        assert_eq!(
            m.mode(ModeReference::Navigation),
            Some(ModeReference::Navigation)
        );
        assert!(m.passes(true, true) && !m.passes(true, false));
        m.mode(ModeReference::Neither);
        assert!(!m.passes(true, true) && !m.passes(true, false));
    }
}
