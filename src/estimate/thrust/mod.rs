//! The thrust channel: a relative mass track from the motors' command
//! against the vertical specific force, a change test on it, and the
//! motors' imbalance that tells a loss of thrust from a payload.
//!
//! # The vertical model
//!
//! The accelerometer's body-z specific force (up positive, about `+g` in
//! hover, at any tilt: thrust acts along body z) is
//!
//! ```text
//! f_z = T / m - d_z                      d_z: a small vertical drag term
//! T   = T_max (V / V_ref)^p  sum_i c(x_i)
//! ```
//!
//! with `x_i` the motor output fractions, `c` the thrust curve of
//! [`crate::thrust_curve`] and `V` the battery's terminal voltage. Per
//! block of `block_s` seconds (means, not samples: vibration aliases into
//! single accelerometer samples, its block mean is near zero), with the
//! mean thrust fraction `cbar = mean_b mean_i c(x_i)`,
//!
//! ```text
//! ln f_z = alpha + beta ln cbar + p ln(V / V_ref) + e,   alpha = ln(n T_max) - ln m
//! y      = beta ln cbar + p ln(V / V_ref) - ln f_z  =  ln m - ln(n T_max) - e
//! ```
//!
//! so `y` is the log mass up to a constant, and a payload is a step in
//! `y` the size of `ln(m_after / m_before)`. With the curve the autopilot
//! states, `beta = 1` and `p` is the curve's voltage exponent.
//!
//! # What is not known, and how each is handled
//!
//! - **The curve** (a wrong MOT_THST_EXPO or spin range): locally the true
//!   `ln sum c` is linear in the assumed one with a slope `beta != 1`;
//!   `beta` is learned from the command's steps on the flight's own climbs
//!   and descents (block differences, [`curve_fit`]), prior `1 +- 0.1`.
//! - **The voltage law** (`p`): learned in the same regression from the
//!   sag under load and over the flight, prior `p0 +- 0.5`.
//! - **Motor spread** (motors that differ): a constant factor in `alpha`
//!   and a constant offset in each motor's share, which the change tests
//!   take as the reference; only changes count.
//! - **Air density**: a factor of `T_max`, in `alpha`; it drifts slowly and
//!   the change test compares the last seconds with the tens before.
//! - **Inflow on climbs** (less thrust per command climbing, more
//!   descending) and the vertical drag `d_z`: a term `k w` in the
//!   autopilot's measured climb rate `w` (else one integrated from `f_z`,
//!   [`curve_fit`]); descents in the vortex-ring range and fast flight (a
//!   large lateral specific force: the airspeed's inflow) are left out by
//!   [`phase`]; what is left is part of `e`, which the change test's
//!   measured contrasts carry ([`contrast`]), and the test decides only
//!   steps above `min_change` (8 %: a manoeuvre's excursion on the real
//!   flights, docs/thrust.md; 20 % on a flight without a logged voltage,
//!   whose pack's sag under load is not modelled).
//! - **Vibration aliasing**: block means; the residual scale is measured,
//!   not assumed.
//! - **Motor lag** (20 to 50 ms): thrust follows the command late; at
//!   block means it is a small part of `e` on climbs.
//! - **The closed loop**: the altitude controller answers a disturbance in
//!   `f_z` with the command, so `e` and `ln cbar` correlate a little;
//!   the priors keep `beta` and `p` from wandering far on that.
//!
//! `e` is serially correlated (gusts, the controller's slow modes): the
//! blocks' scale and their AR(1) coefficient are measured from the
//! differences of consecutive blocks ([`noise`]), every variance of a
//! mean of blocks in the track allows for the correlation, and the change
//! test's variance is its own contrast's, measured on the past blocks.
//!
//! # The parts
//!
//! [`gate`] (which samples count) -> [`blocks`] (block means) -> [`phase`]
//! (which blocks are free flight: not the spool-up, the touchdown, a
//! punch-out) ->
//! [`curve_fit`] (`beta`, `p`, `k` and the levels) -> [`track`] (the relative
//! mass per block with its sd; [`drift`] the level's slow part that sd
//! carries, learned from the flight) -> [`shift`] (the change test on `y`, its
//! scale from [`contrast`]) and
//! [`imbalance`] (the motors' shares and their change test); [`tracker`]
//! runs them on flight samples; [`calibration`] makes the track absolute.
//!
//! # Cost
//!
//! Per sample: the gate (a few comparisons and one curve evaluation per
//! motor) and the block sums. Per block (2 a second): the fit (fixed-size
//! sums), the scans over at most `ref_blocks + window_blocks` blocks per
//! series (`y` and each motor) and the contrasts; measured in
//! `benches/estimators.rs` (group `thrust`).

pub mod blocks;
pub mod calibration;
pub mod config;
pub mod contrast;
pub mod curve_fit;
pub mod drift;
pub mod gate;
pub mod imbalance;
pub mod noise;
pub mod phase;
pub mod shift;
pub mod track;
pub mod tracker;

pub use calibration::ThrustCalibration;
pub use config::ThrustConfig;
pub use tracker::{ThrustOutput, ThrustTracker};
