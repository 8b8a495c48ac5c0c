//! The flight-phase gate on blocks: which blocks of a segment are free
//! flight, where `f_z = T / m` holds with the thrust the command says.
//!
//! Why: on the real flights the drag channel's segment starts at arming
//! or at the autopilot's not-landed flag, while the vehicle still sits on
//! the ground spooling up (`auterion_quadrotor_local`: the collective
//! ramps 0.23 to 0.65 over 10 s at `f_z = g` to 0.01 m/s^2), and ends
//! after the touchdown (the collective falls 40 % in the last second at
//! `f_z = g`). In both the ground carries part of the weight: `y` moves by
//! tens of %, and the command's ramp at constant `f_z` teaches the
//! curve's slope `beta` towards 0. Aggressive vertical flying (ACRO and
//! SPORT on `peterbarker_1`: the collective swinging 0.3 to 0.8) and hard
//! accelerations are where the inflow and the motors' lag break the
//! model. A sample gate cannot see any of these; a block's means can.
//!
//! With `u_b = ln cbar_b` (the block's mean thrust fraction), its
//! exponential mean over every block of the segment (`ubar`, which ends
//! the spool-up) and over the free-flight blocks only (the level `L`),
//!
//! ```text
//! ubar_b = ubar_(b-1) + (u_b - ubar_(b-1)) dt / tau       (tau = COMMAND_TAU_S)
//! L_b    = L_(b-1) + (u_b - L_(b-1)) dt / tau             (free-flight blocks)
//! ```
//!
//! a block is free flight when
//!
//! ```text
//! |f_z - g|             <= max_block_accel         (no hard climb or descent)
//! u_b - L_(b-1)         in [-max_command_drop, +max_command_rise]
//! |u_b - u_(b-1)|       <= max_command_step        (no manoeuvre under way)
//! w_b                   >= -max_descent            (the measured climb rate, where logged)
//! w_b                   <= max_climb
//! accepted_b / seen_b   >= min_free_share          (the sample gate passed most of the block)
//! a_h,b                 <= max_lateral_accel       (the rotors' drag: airspeed)
//! settled                                          (below)
//! ```
//!
//! where the segment is settled once `SETTLE_BLOCKS` consecutive blocks had
//! `|u_b - ubar_(b-1)| <= settle_band` (the spool-up's ramp is over); it
//! stays settled to the segment's end. The level is not moved by the
//! blocks left out, so a punch-out of several seconds stays out (a mean
//! of every block would follow it). A drop of the command is a touchdown
//! or ground effect (less thrust per weight), never an unchanged free
//! flight; a rise beyond a payload's (`max_command_rise`, above the +28 %
//! of issue 18's largest pick-up) is a punch-out. A mass released (or a
//! pick-up beyond the limit) holds the command steady beyond the limit:
//! after [`REANCHOR_BLOCKS`] such blocks that command is the new level, so
//! the channel is blind to it for that long, never for good. The
//! `recover_blocks` after any block left out are left out too (the
//! manoeuvre's wake: the inflow and the controller settle).
//!
//! The last two are where the inflow is not the linear `k w` of
//! [`super::curve_fit`]: a descent faster than about half the rotors'
//! induced velocity enters the vortex-ring range (`erle-pxf` 181 falls at
//! 5 to 10 m/s with the command up 40 % and `f_z` below `g`), and fast
//! flight or a strong wind (`peterbarker_3`: the lateral specific force
//! at 2.5 to 3.9 m/s^2, the command up 30 % at `f_z` below `g`, climb rate
//! 0) changes the rotors' inflow and translational lift with an airspeed
//! massest does not measure. On the 16 real flights 1 % of blocks are
//! beyond each limit; on the simulator none (its `a_h` stays under 0.7).
//!
//! A climb faster than `max_climb` (2 m/s) is out for the same reason as
//! a fast descent: the residual of `y` is +1 to +3.5 % at 0.2 to 2 m/s,
//! linear enough for `k w`, and scatters beyond (erle 181's punch-outs
//! climb at 2 to 6 m/s); the simulator's climbs peak at 1.6 m/s. A block
//! of which the sample gate passed less than `min_free_share` (80 %) is
//! in a manoeuvre in part (body rates beyond the gate's, hard
//! accelerations): its mean is of the calm part's samples only, taken
//! between the manoeuvre's, which is where erle 181's false change was
//! decided (blocks at 79 to 94 s with peak body rates of 3.4 to 4.3
//! rad/s). At 90 % the fsyr-x8 123 flight kept no block at all.
//!
//! Measured on the 16 real flights and the mismatch simulator
//! (`examples/thrust_trace.rs`, docs/thrust.md): the spool-up and the
//! touchdown were 8 of the 42 changes of the ungated channel, the gate
//! with `min_change` 0.1 left 3 (none now, docs/thrust.md); a pick-up in simulation is decided
//! 0.5 to 1 s after it, as without the gate.

use super::blocks::Block;
use super::config::PhaseLimits;
use crate::units::G0;

/// Time constant of the command's mean, s.
pub const COMMAND_TAU_S: f64 = 4.0;
/// Consecutive steady blocks that end the spool-up.
pub const SETTLE_BLOCKS: usize = 6;
/// Consecutive blocks of a steady command beyond the drop or rise limit
/// after which that command is the new level (10 s at 0.5 s blocks).
pub const REANCHOR_BLOCKS: usize = 20;

/// Blocks left out, per reason.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct PhaseCounts {
    /// Free-flight blocks.
    pub accepted: u64,
    /// Before the segment settled (spool-up, take-off).
    pub settling: u64,
    /// The command fell below its mean (touchdown, ground effect).
    pub command_drop: u64,
    /// The command rose far above its mean (a punch-out).
    pub command_rise: u64,
    /// A hard vertical acceleration.
    pub accel: u64,
    /// The command stepping from the block before.
    pub command_step: u64,
    /// A descent in the vortex-ring range (the measured climb rate).
    pub descent: u64,
    /// A climb faster than `max_climb` (the measured climb rate).
    pub climb: u64,
    /// A block whose samples the sample gate left out in part (body
    /// rates, accelerations: a manoeuvre).
    pub manoeuvre: u64,
    /// Fast flight or a strong wind (the lateral specific force).
    pub airspeed: u64,
    /// Within `recover_blocks` after a block left out.
    pub recovering: u64,
}

/// The gate's state within a segment.
#[derive(Debug, Clone)]
pub struct PhaseGate {
    limits: PhaseLimits,
    block_s: f64,
    mean: Option<f64>,
    level: Option<f64>,
    away: usize,
    last: Option<f64>,
    since_out: usize,
    steady: usize,
    settled: bool,
    counts: PhaseCounts,
}

impl PhaseGate {
    /// A gate for blocks of `block_s` seconds.
    pub fn new(limits: PhaseLimits, block_s: f64) -> Self {
        Self {
            limits,
            block_s,
            mean: None,
            level: None,
            away: 0,
            last: None,
            since_out: 0,
            steady: 0,
            settled: false,
            counts: PhaseCounts::default(),
        }
    }

    /// A new segment: not settled, no mean.
    pub fn new_segment(&mut self) {
        self.mean = None;
        self.level = None;
        self.away = 0;
        self.last = None;
        self.since_out = 0;
        self.steady = 0;
        self.settled = false;
    }

    /// The counts so far.
    pub fn counts(&self) -> PhaseCounts {
        self.counts
    }

    /// Whether the block is free flight (module docs); every block moves
    /// the command's mean.
    pub fn accept(&mut self, b: &Block) -> bool {
        let u = b.share.ln();
        if !u.is_finite() {
            return false;
        }
        let step = self.last.replace(u).map_or(0.0, |p| u - p);
        let out = self.judge(b, u, step);
        let c = &mut self.counts;
        match out {
            Some(Out::Settling) => c.settling += 1,
            Some(Out::Accel) => c.accel += 1,
            Some(Out::Drop) => c.command_drop += 1,
            Some(Out::Rise) => c.command_rise += 1,
            Some(Out::Step) => c.command_step += 1,
            Some(Out::Descent) => c.descent += 1,
            Some(Out::Climb) => c.climb += 1,
            Some(Out::Manoeuvre) => c.manoeuvre += 1,
            Some(Out::Airspeed) => c.airspeed += 1,
            None if self.since_out < self.limits.recover_blocks => c.recovering += 1,
            None => c.accepted += 1,
        }
        let accepted = out.is_none() && self.since_out >= self.limits.recover_blocks;
        self.since_out = if out.is_some() { 0 } else { self.since_out + 1 };
        accepted
    }

    fn judge(&mut self, b: &Block, u: f64, step: f64) -> Option<Out> {
        let l = self.limits;
        let w = (self.block_s / COMMAND_TAU_S).min(1.0);
        let prev = *self.mean.get_or_insert(u);
        self.mean = Some(prev + (u - prev) * w);
        if (u - prev).abs() <= l.settle_band {
            self.steady += 1;
        } else {
            self.steady = 0;
        }
        if !self.settled {
            self.settled = self.steady >= SETTLE_BLOCKS;
            return Some(Out::Settling);
        }
        let level = *self.level.get_or_insert(prev);
        let dev = u - level;
        let out = if (b.specific_force - G0).abs() > l.max_block_accel {
            Some(Out::Accel)
        } else if dev < -l.max_command_drop {
            Some(Out::Drop)
        } else if dev > l.max_command_rise {
            Some(Out::Rise)
        } else if step.abs() > l.max_command_step {
            Some(Out::Step)
        } else if b.climb_m_s.is_some_and(|w| w < -l.max_descent) {
            Some(Out::Descent)
        } else if b.climb_m_s.is_some_and(|w| w > l.max_climb) {
            Some(Out::Climb)
        } else if (b.samples as f64) < l.min_free_share * b.seen as f64 {
            Some(Out::Manoeuvre)
        } else if b.lateral_accel > l.max_lateral_accel {
            Some(Out::Airspeed)
        } else {
            None
        };
        // a steady command away from the level for REANCHOR_BLOCKS is the
        // new level (a mass or trim that changed beyond the limits)
        let away = matches!(out, Some(Out::Drop | Out::Rise)) && step.abs() <= l.max_command_step;
        self.away = if away { self.away + 1 } else { 0 };
        if out.is_none() || self.away >= REANCHOR_BLOCKS {
            self.level = Some(level + (u - level) * w);
            if self.away >= REANCHOR_BLOCKS {
                self.level = Some(u);
                self.away = 0;
            }
        }
        out
    }
}

/// Why a block is left out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Out {
    Settling,
    Accel,
    Drop,
    Rise,
    Step,
    Descent,
    Climb,
    Manoeuvre,
    Airspeed,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sample::MAX_MOTORS;

    fn block(share: f64, f: f64) -> Block {
        Block {
            end_s: 0.0,
            specific_force: f,
            share,
            motor_shares: [share; MAX_MOTORS],
            motor_count: 4,
            per_motor: true,
            voltage_v: None,
            climb_m_s: None,
            lateral_accel: 0.0,
            samples: 10,
            seen: 10,
        }
    }

    #[test]
    fn a_spool_up_and_a_touchdown_are_left_out() {
        let mut g = PhaseGate::new(PhaseLimits::default(), 0.5);
        // GIVEN a ramp of the command at f_z = g (on the ground), then a hover
        let ramp: Vec<bool> = (0..20)
            .map(|k| g.accept(&block(0.1 + 0.02 * k as f64, G0)))
            .collect();
        assert!(ramp.iter().all(|a| !a), "{ramp:?}");
        let hover: Vec<bool> = (0..40).map(|_| g.accept(&block(0.5, G0))).collect();
        // THEN the hover is accepted once the command's mean has caught up
        // and been steady SETTLE_BLOCKS blocks (and the recovery is over)
        assert!(hover[..SETTLE_BLOCKS].iter().all(|a| !a), "{hover:?}");
        assert!(hover[30..].iter().all(|a| *a), "{hover:?}");
        // WHEN the command falls by 30 % (a touchdown) THEN it is left out
        assert!(!g.accept(&block(0.35, G0)));
        // and a hard climb, and a punch-out, and the blocks after them
        assert!(!g.accept(&block(0.5, G0 + 3.0)));
        assert!(!g.accept(&block(0.8, G0)));
        assert!(!g.accept(&block(0.5, G0)));
        assert!(!g.accept(&block(0.5, G0)));
        // but a +28 % payload's step is accepted after the recovery
        let after: Vec<bool> = (0..5).map(|_| g.accept(&block(0.5 * 1.28, G0))).collect();
        assert_eq!(after, [false, false, true, true, true]);
        let c = g.counts();
        assert_eq!((c.command_drop, c.accel, c.command_rise), (1, 1, 1));
        assert!(c.settling >= 20 + SETTLE_BLOCKS as u64, "{c:?}");
        // a new segment settles again
        g.new_segment();
        assert!(!g.accept(&block(0.5, G0)));
    }

    #[test]
    fn a_fast_climb_and_a_block_the_sample_gate_cut_into_are_left_out() {
        let mut g = PhaseGate::new(PhaseLimits::default(), 0.5);
        for _ in 0..40 {
            g.accept(&block(0.5, G0));
        }
        assert!(g.accept(&block(0.5, G0)));
        // GIVEN a climb at 3 m/s, then (after the recovery) a block of
        // which the sample gate passed 7 samples of 10
        let fast = Block {
            climb_m_s: Some(3.0),
            ..block(0.5, G0)
        };
        let cut = Block {
            samples: 7,
            ..block(0.5, G0)
        };
        let a: Vec<bool> = [fast, block(0.5, G0), block(0.5, G0), block(0.5, G0), cut]
            .iter()
            .map(|b| g.accept(b))
            .collect();
        // THEN both are left out, the climb's wake with it
        assert_eq!(a, [false, false, false, false, false]);
        let c = g.counts();
        assert_eq!((c.climb, c.manoeuvre), (1, 1));
        // AND a climb at 1.5 m/s (the simulator's largest) is not
        for _ in 0..3 {
            g.accept(&block(0.5, G0));
        }
        let slow = Block {
            climb_m_s: Some(1.5),
            ..block(0.5, G0)
        };
        assert!(g.accept(&slow));
    }
}
