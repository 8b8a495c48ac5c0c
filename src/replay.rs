//! The daemon's estimator over logs, as fast as the machine allows:
//! [`replay`] feeds what [`read_log`] reads to the estimator [`Driver`]
//! exactly as the daemon feeds it live, and summarises. The driver runs on
//! the IMU's clock (sensor time); rows, alerts, segments and changes are
//! given in log time, with the sensor time beside where it helps.

use crate::calibration::Calibration;
use crate::decide::mass_map::MassMap;
use crate::decide::pooled_segments::Pooled;
use crate::detect::{Alert, Severity};
use crate::driver::{Driver, DriverConfig, Event};
use crate::estimate::Method;
pub use crate::ingest::{
    Ingest, Ingested, LogRange, LogStats, ReaderConfig, SampleCounters, read_log,
};
use crate::logs::{LogFormat, RecordStats};
use crate::pipeline::{Channel, Output, Pipeline};
use crate::sample::Input;
use serde::{Serialize, Serializer};
use std::collections::BTreeMap;
use std::io::{self, Read};

/// Replay settings: the reader's and the driver's.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayConfig {
    /// Logs to samples.
    pub reader: ReaderConfig,
    /// The estimator.
    pub driver: DriverConfig,
}

/// One row of the time series (one pipeline re-solve).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// Log time, s since the first record.
    pub t_s: f64,
    /// Fused IV mass, kg.
    pub mass_kg: Option<f64>,
    /// Its sd, kg.
    pub mass_sd_kg: Option<f64>,
    /// Change against the reference mass, kg.
    pub change_kg: Option<f64>,
    /// Fused EKF mass, kg.
    pub mass_ekf_kg: Option<f64>,
    /// Roll ratio, 1/s.
    pub a_roll: Option<f64>,
    /// Sd of the roll ratio.
    pub a_roll_sd: Option<f64>,
    /// Pitch ratio, 1/s.
    pub a_pitch: Option<f64>,
    /// Sd of the pitch ratio.
    pub a_pitch_sd: Option<f64>,
    /// Relative sd of the mass (the excitation measure).
    pub rel_sd: Option<f64>,
    /// Start of the segment the mass is over, log time s.
    pub segment_start_s: Option<f64>,
    /// Alerts raised at this time, joined by " | ".
    pub alerts: String,
    /// The same time on the IMU's clock (the driver's), s.
    pub sensor_t_s: f64,
}

impl Row {
    /// The row of output `o`, whose ratios are on the pipeline's `axes`.
    fn of(o: &Output, axes: &[&str], log_t_s: f64, to_log: f64) -> Self {
        let axis = |name: &str| {
            let i = axes.iter().position(|a| *a == name)?;
            o.ratio.get(i).copied().flatten()
        };
        Self {
            t_s: log_t_s,
            mass_kg: o.mass.map(|m| m.mass),
            mass_sd_kg: o.mass.map(|m| m.sd()),
            change_kg: o.change_kg,
            mass_ekf_kg: o.mass_ekf.map(|m| m.mass),
            a_roll: axis("roll").map(|r| r.mean),
            a_roll_sd: axis("roll").map(|r| r.sd()),
            a_pitch: axis("pitch").map(|r| r.mean),
            a_pitch_sd: axis("pitch").map(|r| r.sd()),
            rel_sd: o.mass.map(|m| m.sd() / m.mass),
            segment_start_s: o.segment_start_s.map(|t| t + to_log),
            alerts: o
                .alerts
                .iter()
                .map(|a| format!("{:?}: {}", a.severity, a.text))
                .collect::<Vec<_>>()
                .join(" | "),
            sensor_t_s: o.t_s,
        }
    }
}

/// One alert of a summary (interface.md): log time, and the IMU's clock.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AlertSummary {
    /// Seconds since the log's first record.
    pub t_s: f64,
    /// The same time on the IMU's clock (the driver's), s.
    pub sensor_t_s: f64,
    /// How serious.
    pub severity: Severity,
    /// The text as published.
    pub text: String,
}

impl AlertSummary {
    fn of(a: &Alert, log_t_s: f64) -> Self {
        Self {
            t_s: log_t_s,
            sensor_t_s: a.t_s,
            severity: a.severity,
            text: a.text.clone(),
        }
    }
}

/// One method's final estimate in a summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MethodSummary {
    /// Mass fused over axes, kg (needs a calibration).
    pub mass_kg: Option<f64>,
    /// Its sd, kg.
    pub mass_sd_kg: Option<f64>,
    /// Ratio and sd per axis, 1/s.
    pub ratio: BTreeMap<String, [f64; 2]>,
    /// Per axis the pipeline ran that has no ratio in `ratio`: why.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub no_ratio: BTreeMap<String, String>,
    /// The thrust channel only: its current level against the segment's
    /// start, `m / m_start`, and its sd (a relative track, with or without
    /// a calibration).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub relative_mass: Option<[f64; 2]>,
    /// What a reader must know before using this method's numbers (the
    /// reference methods that are biased by design), else absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub caveat: Option<String>,
}

/// One segment of a summary (interface.md), log time.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SegmentSummary {
    /// Start, s since the first record.
    pub t_start_s: f64,
    /// End, s.
    pub t_end_s: f64,
    /// Fused IV mass, kg.
    pub mass_kg: Option<f64>,
    /// Its sd, kg.
    pub mass_sd_kg: Option<f64>,
    /// Axes with an estimate.
    pub axes: Vec<String>,
}

/// One axis's ratio pooled over a span's segments by inverse variance,
/// its sd inflated by the segments' scatter (`crate::decide::pooled_segments`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PooledAxis {
    /// The pooled ratio, 1/s.
    pub ratio: f64,
    /// Its sd, `factor` times the inverse-variance sd, 1/s.
    pub sd: f64,
    /// Segments pooled (those with a ratio on this axis).
    pub segments: usize,
    /// The segments' scatter about the pool, `sum (a_k - a)^2 / sd_k^2`.
    pub chi2: f64,
    /// Its degrees of freedom, `segments - 1`.
    pub dof: usize,
    /// `max(1, sqrt(chi2 / dof))`, the sd's inflation.
    pub factor: f64,
}

impl PooledAxis {
    fn of(p: &Pooled) -> Self {
        Self {
            ratio: p.ratio.mean,
            sd: p.ratio.sd(),
            segments: p.segments,
            chi2: p.chi2,
            dof: p.dof,
            factor: p.factor,
        }
    }
}

/// The ratios of a summary pooled over segments, per axis.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct PooledSummary {
    /// Since take-off or the last decided change (flight-mode, IMU-rate
    /// and gap splits are not changes): what `mass_kg` is made of.
    pub flight: BTreeMap<String, PooledAxis>,
    /// Since the last decided change, across the log's flights: for
    /// comparison only (the same vehicle and mass where no change was found).
    pub since_change: BTreeMap<String, PooledAxis>,
}

impl PooledSummary {
    fn of(p: &Pipeline, axes: &[&str]) -> Self {
        let named = |pooled: Vec<Option<Pooled>>| {
            axes.iter()
                .zip(pooled)
                .filter_map(|(n, q)| Some((n.to_string(), PooledAxis::of(&q?))))
                .collect()
        };
        Self {
            flight: named(p.history().pooled(axes.len())),
            since_change: named(p.history().pooled_since_change(axes.len())),
        }
    }
}

/// The mass of a span's pooled ratios through the pipeline's drag laws.
fn pooled_mass(p: &Pipeline, axes: usize) -> Option<crate::drag_law::MassEstimate> {
    let masses = MassMap::new(p.laws().map(<[_]>::to_vec), axes).ok()?;
    let pooled: Vec<_> = p
        .history()
        .pooled(axes)
        .iter()
        .map(|q| q.map(|q| q.ratio))
        .collect();
    masses.fused_gaussians(&pooled)
}

/// One decided change of a summary (interface.md), log time.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChangeSummary {
    /// Estimated time of the change, s since the first record.
    pub t_s: f64,
    /// When it was decided, s.
    pub detected_t_s: f64,
    /// Change of mass, kg.
    pub delta_kg: Option<f64>,
    /// Its sd, kg.
    pub delta_sd_kg: Option<f64>,
    /// Relative change of the drag-to-mass ratio.
    pub ratio_change: f64,
    /// The scan statistic and its threshold (chi-square scale).
    pub statistic: f64,
    /// The threshold of the configured false-alarm rate.
    pub threshold: f64,
    /// Which channel decided it: `drag`, `thrust` or `both`.
    pub channel: Channel,
}

/// What became of one file of a replay (interface.md's `status`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FileStatus {
    /// A mass was estimated.
    Ok,
    /// Ratios only: no calibration to make a mass of them.
    NoCalibration,
    /// The IMU rate is outside the range the estimators accept.
    ImuRateTooLow,
    /// No IMU stream.
    NoImu,
    /// No flight sample (disarmed throughout, or every sample rejected).
    NoFlight,
    /// Too few flight samples for an estimate.
    TooShort,
    /// No record of any supported format.
    NotALog,
    /// The file could not be read, or the pipeline refused its settings
    /// (see `note`).
    Error,
}

impl FileStatus {
    /// Every status, as the summary's reader may meet it.
    pub const ALL: [FileStatus; 8] = [
        Self::Ok,
        Self::NoCalibration,
        Self::ImuRateTooLow,
        Self::NoImu,
        Self::NoFlight,
        Self::TooShort,
        Self::NotALog,
        Self::Error,
    ];

    /// The name in a summary: "ok", "no_calibration", ...
    pub fn name(self) -> &'static str {
        match self {
            Self::Ok => "ok",
            Self::NoCalibration => "no_calibration",
            Self::ImuRateTooLow => "imu_rate_too_low",
            Self::NoImu => "no_imu",
            Self::NoFlight => "no_flight",
            Self::TooShort => "too_short",
            Self::NotALog => "not_a_log",
            Self::Error => "error",
        }
    }
}

impl std::fmt::Display for FileStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A file's format in a summary: the log's, or "unknown" for a file that
/// could not be read at all.
fn format_or_unknown<S: Serializer>(f: &Option<LogFormat>, s: S) -> Result<S::Ok, S::Error> {
    match f {
        Some(f) => f.serialize(s),
        None => s.serialize_str("unknown"),
    }
}

/// The per-file summary of interface.md.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// The log.
    pub file: String,
    /// Its format ("tlog", "ulog" or "dataflash"); None ("unknown") for a
    /// file that could not be read.
    #[serde(serialize_with = "format_or_unknown")]
    pub format: Option<LogFormat>,
    /// What became of it.
    pub status: FileStatus,
    /// The status in words.
    pub note: String,
    /// Measured IMU rate, Hz.
    pub imu_rate_hz: Option<f64>,
    /// Final mass, kg: the span since take-off or the last change, its
    /// segments pooled (`pooled.flight`).
    pub mass_kg: Option<f64>,
    /// Its sd, kg.
    pub mass_sd_kg: Option<f64>,
    /// Final change against the reference mass, kg.
    pub payload_change_kg: Option<f64>,
    /// The method behind `mass_kg`.
    pub method: String,
    /// Every method on the last segment.
    pub estimates: BTreeMap<String, MethodSummary>,
    /// The segments, oldest first.
    pub segments: Vec<SegmentSummary>,
    /// The ratios pooled over the segments of a span.
    pub pooled: PooledSummary,
    /// The changes decided.
    pub changes: Vec<ChangeSummary>,
    /// Every alert raised.
    pub alerts: Vec<AlertSummary>,
    /// What a pilot should know about the estimate (information, never an
    /// alert: "too little manoeuvring" where the final mass is too
    /// uncertain for a land-now decision).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
    /// Record counters (interface.md's `messages`), in any format.
    pub messages: RecordStats,
    /// Samples.
    pub samples: SampleCounters,
    /// The part of the log replayed (`--from`, `--to`), where not all of it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub range: Option<LogRange>,
}

impl Summary {
    /// The summary of a file that could not be read at all (`status`
    /// "error"): it is still reported, beside the files that could.
    pub fn unreadable(file: &str, note: String) -> Self {
        Self {
            file: file.to_string(),
            format: None,
            status: FileStatus::Error,
            note,
            imu_rate_hz: None,
            mass_kg: None,
            mass_sd_kg: None,
            payload_change_kg: None,
            method: Method::Ivb.name().to_string(),
            estimates: BTreeMap::new(),
            segments: Vec::new(),
            pooled: PooledSummary::default(),
            changes: Vec::new(),
            alerts: Vec::new(),
            notes: Vec::new(),
            messages: RecordStats::default(),
            samples: SampleCounters::default(),
            range: None,
        }
    }

    /// True when the file could not be used as a log at all.
    pub fn failed(&self) -> bool {
        matches!(self.status, FileStatus::Error | FileStatus::NotALog)
    }

    /// The format's name, "unknown" for a file that could not be read.
    pub fn format_name(&self) -> &'static str {
        self.format.map_or("unknown", LogFormat::name)
    }
}

/// Replays one log through the driver; `on_row` gets every re-solve.
pub fn replay<R: Read>(
    r: R,
    file: &str,
    cfg: &ReplayConfig,
    calibration: Option<&Calibration>,
    mut on_row: impl FnMut(&Row),
) -> io::Result<Summary> {
    let mut driver = Driver::new(cfg.driver.clone(), calibration);
    let axes = driver.axis_names();
    let mut alerts = Vec::new();
    let mut last: Option<Output> = None;
    // log time minus sensor time of the latest sample (the driver runs on
    // the IMU's clock; the summary speaks log time)
    let mut to_log = 0.0;
    // log time of the latest sample: outputs come only from samples
    let mut log_t = 0.0;
    let stats = read_log(r, &cfg.reader, |input| {
        if let Input::Sample(s) = &input {
            to_log = s.t_s - s.sensor_s;
            log_t = s.t_s;
        }
        for ev in driver.feed_ref(&input) {
            if let Event::Output(out) = ev {
                on_row(&Row::of(&out, &axes, log_t, to_log));
                alerts.extend(out.alerts.iter().map(|a| AlertSummary::of(a, log_t)));
                last = Some(*out);
            }
        }
    })?;
    let outcome = Outcome {
        pipeline: driver.pipeline(),
        last: last.as_ref(),
        calibrated: calibration.is_some(),
        setup_error: driver.setup_error().map(str::to_string),
        to_log,
        axes,
    };
    Ok(summarise(file, &stats, outcome, alerts, cfg))
}

/// How a replay ended.
struct Outcome<'a> {
    pipeline: Option<&'a Pipeline>,
    last: Option<&'a Output>,
    calibrated: bool,
    setup_error: Option<String>,
    to_log: f64,
    /// The pipeline's axes by name, in its order.
    axes: Vec<&'static str>,
}

fn status(stats: &LogStats, o: &Outcome<'_>, cfg: &ReplayConfig) -> (FileStatus, String) {
    let (lo, hi) = (cfg.reader.min_rate_hz, cfg.reader.max_rate_hz);
    if stats.messages.read == 0 {
        let note = match stats.format {
            LogFormat::Tlog => format!(
                "not a log: no MAVLink frame, ULog header or DataFlash FMT record in {} bytes",
                stats.messages.bytes
            ),
            f => format!(
                "no records: a {} header and no record in {} bytes",
                f.name(),
                stats.messages.bytes
            ),
        };
        return (FileStatus::NotALog, note);
    }
    match (&o.setup_error, stats.imu_rate_hz, o.pipeline, o.last) {
        (Some(e), _, _, _) => (FileStatus::Error, format!("pipeline: {e}")),
        (_, None, _, _) if stats.outside_range > 0 => (
            FileStatus::NoImu,
            format!(
                "no IMU sample in the range replayed (--from, --to): {} outside it",
                stats.outside_range
            ),
        ),
        (_, None, _, _) => (FileStatus::NoImu, "no IMU stream from the vehicle".to_string()),
        (_, Some(hz), None, _) if hz < lo || hz > hi => (
            FileStatus::ImuRateTooLow,
            format!("IMU at {hz:.1} Hz, outside {lo:.0} to {hi:.0} Hz: too slow to estimate, nothing estimated, no alert"),
        ),
        (_, _, None, _) if !stats.ever_armed => (
            FileStatus::NoFlight,
            "disarmed throughout: no flight to estimate from, nothing estimated, no alert".to_string(),
        ),
        (_, _, None, _) => (
            FileStatus::NoFlight,
            format!(
                "armed, but no flight sample: {}; nothing estimated, no alert",
                no_sample_reason(stats)
            ),
        ),
        (_, _, Some(_), None) => (
            FileStatus::TooShort,
            format!(
                "{} usable flight samples, less than the {:.0} s an estimate needs: nothing estimated, no alert",
                stats.samples.used, cfg.driver.pipeline.min_window_s
            ),
        ),
        _ if !o.calibrated => (
            FileStatus::NoCalibration,
            "no calibration: the ratios a = lambda/m are reported; a mass needs one (massest calibrate)".to_string(),
        ),
        _ => (FileStatus::Ok, "mass estimated".to_string()),
    }
}

/// Why an armed log gave no flight sample, from the counters.
fn no_sample_reason(stats: &LogStats) -> String {
    let r = &stats.rejects;
    let reasons = [
        (
            r.no_reference,
            "in flight before any pilot reference (input.reference_source)",
        ),
        (
            r.gap,
            "the IMU stream has holes longer than input.gap_periods",
        ),
        (r.ground, "the autopilot reports the vehicle on the ground"),
        (stats.rate_out_of_range, "the IMU rate is out of range"),
        (
            r.nan + r.saturated,
            "the IMU values are not finite or saturated",
        ),
    ];
    match reasons
        .iter()
        .filter(|(n, _)| *n > 0)
        .max_by_key(|(n, _)| *n)
    {
        Some((n, why)) => format!("{n} samples rejected, most because {why}"),
        None => "no IMU sample while armed".to_string(),
    }
}

/// Why an axis has no ratio though its estimator ran: at the floor.
pub const AT_FLOOR: &str = "the ratio is at its floor (below 0.001 1/s): the flight shows no drag on this axis (too little manoeuvring on it, or an attitude drift); fly left-right manoeuvres on it";

/// Why an axis has no ratio: no segment long enough with it.
pub const NOT_SOLVED: &str = "no solve on this axis (no segment long enough)";

fn method_summaries(p: &Pipeline, axes: &[&str]) -> BTreeMap<String, MethodSummary> {
    let laws = p.laws();
    let mut out = BTreeMap::new();
    for (method, per_axis) in p.method_estimates() {
        let mut ratio = BTreeMap::new();
        let mut no_ratio = BTreeMap::new();
        let mut masses = Vec::new();
        for (i, (e, name)) in per_axis.iter().zip(axes).enumerate() {
            let Some(e) = *e else {
                no_ratio.insert(name.to_string(), NOT_SOLVED.to_string());
                continue;
            };
            // a ratio at its floor is no estimate: nor is the mass it makes
            if !crate::model::is_ratio_estimate(e.mean) {
                no_ratio.insert(name.to_string(), AT_FLOOR.to_string());
                continue;
            }
            ratio.insert(name.to_string(), [e.mean, e.sd()]);
            if let Some(m) = laws.and_then(|l| l[i].mass(e.mean, e.var).ok()) {
                masses.push(m);
            }
        }
        let fused = crate::estimate::fuse::fuse(&masses);
        out.insert(
            method.name().to_string(),
            MethodSummary {
                mass_kg: fused.map(|m| m.mass),
                mass_sd_kg: fused.map(|m| m.sd()),
                ratio,
                no_ratio,
                relative_mass: None,
                caveat: caveat(method),
            },
        );
    }
    if let Some(t) = p.thrust() {
        let mass = t.mass_now();
        out.insert(
            "thrust".to_string(),
            MethodSummary {
                mass_kg: mass.map(|m| m.mass),
                mass_sd_kg: mass.map(|m| m.sd()),
                ratio: BTreeMap::new(),
                no_ratio: BTreeMap::new(),
                relative_mass: t
                    .last()
                    .and_then(|o| o.level_mass)
                    .map(|g| [g.mean, g.sd()]),
                caveat: None,
            },
        );
    }
    out
}

/// The methods kept in a summary for comparison only.
fn caveat(m: Method) -> Option<String> {
    match m {
        Method::Ls => Some(
            "least squares: biased by the noise on both signals in closed loop (the paper's reference method); not an estimate to use".into(),
        ),
        Method::Iv => Some(
            "the paper's IV without the bias term: biased by an uncorrected gyro bias; the published mass is ivb".into(),
        ),
        _ => None,
    }
}

fn segment_summaries(p: &Pipeline, axes: &[&str], to_log: f64) -> Vec<SegmentSummary> {
    p.segments()
        .iter()
        .map(|s| SegmentSummary {
            t_start_s: s.t_start_s + to_log,
            t_end_s: s.t_end_s + to_log,
            mass_kg: s.mass.map(|m| m.mass),
            mass_sd_kg: s.mass.map(|m| m.sd()),
            axes: s
                .ratio
                .iter()
                .zip(axes)
                .filter(|(r, _)| r.is_some_and(|r| crate::model::is_ratio_estimate(r.mean)))
                .map(|(_, n)| n.to_string())
                .collect(),
        })
        .collect()
}

fn change_summaries(p: &Pipeline, to_log: f64) -> Vec<ChangeSummary> {
    p.changes()
        .iter()
        .map(|c| ChangeSummary {
            t_s: c.t_s + to_log,
            detected_t_s: c.detected_t_s + to_log,
            delta_kg: c.delta.map(|d| d.mass),
            delta_sd_kg: c.delta.map(|d| d.sd()),
            ratio_change: c.rel_change.mean,
            statistic: c.stat,
            threshold: match c.channel {
                Channel::Thrust => p.thrust().map_or(f64::NAN, |t| t.threshold()),
                _ => p.threshold(),
            },
            channel: c.channel,
        })
        .collect()
}

/// The notes of a summary: what the final output says about the estimate.
fn notes(last: Option<&Output>, cfg: &ReplayConfig) -> Vec<String> {
    let Some(o) = last.filter(|o| o.too_little_manoeuvring) else {
        return Vec::new();
    };
    let rel = o.mass.map_or(f64::NAN, |m| m.sd() / m.mass);
    vec![format!(
        "too little manoeuvring: the mass's relative sd ({:.0} %) is above alerts.land_max_rel_sd ({:.0} %), so no land-now decision is made; fly left-right manoeuvres on both axes",
        100.0 * rel,
        100.0 * cfg.driver.pipeline.detector.max_rel_sd
    )]
}

fn summarise(
    file: &str,
    stats: &LogStats,
    o: Outcome<'_>,
    alerts: Vec<AlertSummary>,
    cfg: &ReplayConfig,
) -> Summary {
    let (status, note) = status(stats, &o, cfg);
    let estimates = o
        .pipeline
        .map(|p| method_summaries(p, &o.axes))
        .unwrap_or_default();
    // the headline is the named method's (ivb) ratios pooled over the
    // span since take-off: with one segment, exactly estimates.ivb's mass
    let method = Method::Ivb.name();
    let mass = o.pipeline.and_then(|p| pooled_mass(p, o.axes.len()));
    Summary {
        file: file.to_string(),
        format: Some(stats.format),
        status,
        note,
        imu_rate_hz: stats.imu_rate_hz,
        mass_kg: mass.map(|m| m.mass),
        mass_sd_kg: mass.map(|m| m.sd()),
        payload_change_kg: o.last.and_then(|l| l.change_kg),
        method: method.to_string(),
        estimates,
        segments: o
            .pipeline
            .map(|p| segment_summaries(p, &o.axes, o.to_log))
            .unwrap_or_default(),
        pooled: o
            .pipeline
            .map(|p| PooledSummary::of(p, &o.axes))
            .unwrap_or_default(),
        changes: o
            .pipeline
            .map(|p| change_summaries(p, o.to_log))
            .unwrap_or_default(),
        alerts,
        notes: notes(o.last, cfg),
        messages: stats.messages.clone(),
        samples: stats.samples.clone(),
        range: cfg.reader.range,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// GIVEN every file status WHEN serialised THEN the JSON is the name
    /// the text output prints (interface.md's spelling).
    #[test]
    fn status_names_are_the_json() {
        for s in FileStatus::ALL {
            let json = serde_json::to_string(&s).unwrap();
            assert_eq!(json, format!("\"{}\"", s.name()));
        }
        assert_eq!(FileStatus::NotALog.name(), "not_a_log");
    }

    /// GIVEN a file that could not be read WHEN summarised THEN its format
    /// is "unknown" and a read one's the format's name.
    #[test]
    fn an_unreadable_file_has_format_unknown() {
        let s = Summary::unreadable("x", "gone".into());
        let v = serde_json::to_value(&s).unwrap();
        assert_eq!(v["format"], "unknown");
        assert_eq!(v["status"], "error");
        assert!(s.failed());
        let read = Summary {
            format: Some(LogFormat::DataFlash),
            ..s
        };
        assert_eq!(serde_json::to_value(&read).unwrap()["format"], "dataflash");
        assert_eq!(read.format_name(), "dataflash");
    }
}
