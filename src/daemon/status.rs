//! The status file: the counters of a replay summary and the latest
//! estimate, as JSON rewritten (atomically) every second.

use super::thrust_watch::ThrustChannelStatus;
use crate::detect::Alert;
use crate::ingest::SampleCounters;
use crate::logs::RecordStats;
use crate::pipeline::{Channel, Output};
use serde::Serialize;
use std::path::Path;

/// The latest estimate.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Estimate {
    /// Sensor time of the estimate (the IMU's clock), s.
    pub t_s: f64,
    /// Mass, kg.
    pub mass_kg: Option<f64>,
    /// Its sd, kg.
    pub mass_sd_kg: Option<f64>,
    /// Change against the reference, kg.
    pub change_kg: Option<f64>,
    /// EKF mass, kg.
    pub mass_ekf_kg: Option<f64>,
    /// Ratio per axis, 1/s.
    pub ratio: Vec<Option<f64>>,
    /// What a pilot should know about the estimate (information, never an
    /// alert): "too little manoeuvring" while the mass is too uncertain for
    /// a land-now decision.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<&'static str>,
}

/// A change of mass as the status file says it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ChangeSeen {
    /// Its estimated time, s of sensor time.
    pub t_s: f64,
    /// When it was decided, s of sensor time.
    pub detected_t_s: f64,
    /// Which channel decided it: `drag`, `thrust` or `both`.
    pub channel: Channel,
    /// The size, kg (with a calibration).
    pub delta_kg: Option<f64>,
}

/// Everything the status file says.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Status {
    /// Frames, counted as a replay summary counts a tlog's records
    /// (`read` and `by_type` of the frames received and used: signature
    /// accepted where signing is on; `corrupt` receives that did not
    /// frame; `undecodable` frames whose payload did not decode).
    pub messages: RecordStats,
    /// Samples.
    pub samples: SampleCounters,
    /// Measured IMU rate, Hz.
    pub imu_rate_hz: Option<f64>,
    /// The vehicle's system id.
    pub vehicle: Option<u8>,
    /// Its heartbeat is current.
    pub link_up: bool,
    /// No IMU data: the estimate is stale.
    pub stale: bool,
    /// A calibration is in use.
    pub calibrated: bool,
    /// Stream requests sent, accepted, refused.
    pub stream_requests: u64,
    /// Accepted.
    pub stream_acks: u64,
    /// Refused.
    pub stream_refusals: u64,
    /// Alerts published.
    pub alerts: u64,
    /// "no IMU data" warnings.
    pub no_imu_events: u64,
    /// Failed sends.
    pub send_errors: u64,
    /// With signing: frames validly signed.
    pub signed_valid: u64,
    /// With signing: unsigned frames (dropped when signing is required).
    pub unsigned: u64,
    /// With signing: frames with a wrong or replayed signature (always dropped).
    pub bad_signature: u64,
    /// From the arrival of the sample whose re-solve raised the last alert to the alert leaving, ms.
    pub alert_delay_ms_last: Option<f64>,
    /// The largest such delay, ms.
    pub alert_delay_ms_max: f64,
    /// The latest estimate.
    pub estimate: Option<Estimate>,
    /// The thrust channel: on or not, its inputs counted, stale.
    pub thrust_channel: ThrustChannelStatus,
    /// The last change of mass decided, and which channel decided it.
    pub last_change: Option<ChangeSeen>,
    /// The last alerts published (at most [`RECENT_ALERTS`]), oldest
    /// first; `t_s` is sensor time, as a replay's `alerts[].sensor_t_s`.
    pub recent_alerts: Vec<Alert>,
}

/// The note of an estimate too uncertain for a land-now decision.
pub const TOO_LITTLE_MANOEUVRING: &str =
    "too little manoeuvring: the mass is too uncertain for a land-now decision";

/// How many alerts the status file keeps.
pub const RECENT_ALERTS: usize = 32;

impl Status {
    /// An empty status.
    pub fn new(calibrated: bool) -> Self {
        Self {
            calibrated,
            ..Self::default()
        }
    }

    /// Records a published alert.
    pub fn alert(&mut self, a: &Alert) {
        self.alerts += 1;
        if self.recent_alerts.len() == RECENT_ALERTS {
            self.recent_alerts.remove(0);
        }
        self.recent_alerts.push(a.clone());
    }

    /// Keeps the change `out` decided, if any.
    pub fn change(&mut self, out: &Output) {
        if let Some(c) = out.change {
            self.last_change = Some(ChangeSeen {
                t_s: c.t_s,
                detected_t_s: c.detected_t_s,
                channel: c.channel,
                delta_kg: c.delta.map(|d| d.mass),
            });
        }
    }

    /// Takes the latest pipeline output.
    pub fn set_estimate(&mut self, out: Option<&Output>) {
        self.estimate = out.map(|o| Estimate {
            t_s: o.t_s,
            mass_kg: o.mass.map(|m| m.mass),
            mass_sd_kg: o.mass.map(|m| m.sd()),
            change_kg: o.change_kg,
            mass_ekf_kg: o.mass_ekf.map(|m| m.mass),
            ratio: o.ratio.iter().map(|r| r.map(|r| r.mean)).collect(),
            note: o.too_little_manoeuvring.then_some(TOO_LITTLE_MANOEUVRING),
        });
        if out.is_some() {
            self.calibrated = out.is_some_and(|o| o.mass.is_some()) || self.calibrated;
        }
    }

    /// Writes the file atomically (temporary file and rename).
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        let tmp = path.with_extension("json.tmp");
        std::fs::write(
            &tmp,
            serde_json::to_string_pretty(self).map_err(std::io::Error::other)? + "\n",
        )?;
        std::fs::rename(&tmp, path)
    }
}

/// The status file: where, when next, and whether a failure was already
/// reported (a full disk is said once, not every second).
#[derive(Debug)]
pub struct StatusFile {
    path: std::path::PathBuf,
    failing: bool,
}

impl StatusFile {
    /// The file at `path`.
    pub fn new(path: std::path::PathBuf) -> Self {
        Self {
            path,
            failing: false,
        }
    }

    /// Writes `status`; a failure is logged once until a write works again.
    pub fn write(&mut self, status: &Status) {
        match status.write(&self.path) {
            Ok(()) => self.failing = false,
            Err(e) if !self.failing => {
                self.failing = true;
                tracing::warn!(
                    "status file {}: {e} (said once until it works)",
                    self.path.display()
                );
            }
            Err(_) => {}
        }
    }
}
