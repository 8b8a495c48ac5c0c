//! The pipeline's records: a segment of one mass, a decided change and
//! what one decision produced. Plain data, shared by the pipeline's parts
//! ([`super::history`], [`super::change_decider`]) and by
//! `crate::pipeline`, which re-exports them.

use crate::detect::{Alert, PayloadChange};
use crate::drag_law::MassEstimate;
use crate::estimate::fuse::Gaussian;
use crate::estimate::segment_solve::RunRatio;

/// Which channel decided a change.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Channel {
    /// The lateral drag ratio (the segment IV's change scan).
    Drag,
    /// Thrust per command against the vertical specific force.
    Thrust,
    /// Both, each on its own data.
    Both,
}

/// A change the segment estimator or the thrust channel decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Change {
    /// Estimated time of the change, s (a take-off for a change between flights).
    pub t_s: f64,
    /// When it was decided, s.
    pub detected_t_s: f64,
    /// Change of mass with its variance, kg (with a calibration).
    pub delta: Option<MassEstimate>,
    /// The mass after it: the mass before plus the change, kg.
    pub mass_after_kg: Option<f64>,
    /// Relative change of the deciding channel's ratio (drag to mass, or
    /// command to specific force) with its variance.
    pub rel_change: Gaussian,
    /// The statistic `T` (chi-square scale; its threshold in
    /// `Pipeline::threshold`, or the thrust channel's).
    pub stat: f64,
    /// Which channel decided it.
    pub channel: Channel,
}

impl Change {
    /// The change as the detector weighs it (with a calibration).
    pub fn payload(&self) -> Option<PayloadChange> {
        let (d, m) = self.delta.zip(self.mass_after_kg)?;
        Some(PayloadChange {
            delta_kg: d.mass,
            delta_sd_kg: d.sd(),
            mass_kg: m,
        })
    }
}

/// One segment: a stretch of flight of one mass.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Start, s.
    pub t_start_s: f64,
    /// End (the last block so far for the current one), s.
    pub t_end_s: f64,
    /// Fused IV mass (with a calibration).
    pub mass: Option<MassEstimate>,
    /// Ratio per axis as published ([`published`]), 1/s.
    pub ratio: Vec<Option<Gaussian>>,
}

impl Segment {
    /// A mass or a ratio on some axis: something the next flight can be
    /// compared with.
    pub fn has_estimate(&self) -> bool {
        self.mass.is_some() || self.ratio.iter().any(|r| r.is_some())
    }
}

/// What one closed block produced.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    /// Time, s.
    pub t_s: f64,
    /// The current segment's IV mass fused over axes (None: no valid estimate).
    pub mass: Option<MassEstimate>,
    /// EKF mass fused over axes.
    pub mass_ekf: Option<MassEstimate>,
    /// The thrust channel's mass (after a payload it decided: the mass
    /// before times its step), kg.
    pub mass_thrust: Option<MassEstimate>,
    /// Change against the reference mass, kg.
    pub change_kg: Option<f64>,
    /// Ratio per axis from the segment IV as published ([`published`]), 1/s.
    pub ratio: Vec<Option<Gaussian>>,
    /// Start of the current segment, s.
    pub segment_start_s: Option<f64>,
    /// A change decided now.
    pub change: Option<Change>,
    /// Alerts raised now.
    pub alerts: Vec<Alert>,
    /// The mass is too uncertain for a land-now decision (the detector's
    /// [`crate::detect::Detector::too_little_manoeuvring`]): information
    /// about the estimate, not an alert.
    pub too_little_manoeuvring: bool,
}

impl Output {
    /// The drag channel's output and the thrust channel's of one sample as
    /// one: the thrust channel's change first, the alerts of both.
    pub fn merged(drag: Option<Output>, thrust: Option<Output>) -> Option<Output> {
        match (drag, thrust) {
            (Some(mut d), Some(t)) => {
                d.change = t.change.or(d.change);
                d.alerts.splice(0..0, t.alerts);
                Some(d)
            }
            (d, t) => d.or(t),
        }
    }
}

/// A segment IV ratio as published: its value with the square of its
/// stated sd. The sd is the number published (time series, status file,
/// summary); carrying its square, rather than the stated variance it came
/// from, makes every later use (the summary's per-method mass, the
/// between-flights comparison) start from exactly the published number:
/// `sqrt(sd * sd) == sd` in floating point, `sqrt(var)^2 == var` is not.
pub fn published(r: &RunRatio) -> Gaussian {
    let sd = r.sd();
    Gaussian::new(r.a, sd * sd)
}

/// [`published`] per axis.
pub fn published_all(ratios: &[Option<RunRatio>]) -> Vec<Option<Gaussian>> {
    ratios.iter().map(|r| r.as_ref().map(published)).collect()
}
