//! The calibration file: versioned JSON with the drag law of each axis,
//! the exponent, the reference mass and sample rate, and when and from
//! what it was made; where the flights carried the motors' outputs, the
//! thrust channel's calibration beside them (`thrust`, optional: a file
//! without it loads as before and the thrust channel stays relative). Written atomically (temporary file, fsync, rename,
//! fsync of the directory), so a crash leaves the old file or the new one.

use crate::drag_law::DragLaw;
use crate::estimate::thrust::ThrustCalibration;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;
use thiserror::Error;

/// The format name in every file.
pub const FORMAT: &str = "massest-calibration";
/// The format version this build reads and writes.
pub const VERSION: u32 = 1;

/// A calibration that could not be read or written.
#[derive(Debug, Error)]
pub enum CalibrationError {
    /// The file system said no.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Not JSON of this format.
    #[error("{path}: not a massest calibration: {reason}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
}

/// One flight the calibration was made from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Source {
    /// The log.
    pub file: String,
    /// Its known mass, kg.
    pub mass_kg: f64,
    /// Ratio per axis, 1/s, with its sd.
    pub ratio: BTreeMap<String, [f64; 2]>,
    /// In-flight samples used.
    pub samples: u64,
}

/// One axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisCalibration {
    /// Drag coefficient at the reference mass, N s/m.
    pub lambda_ns_m: f64,
    /// Its sd.
    pub lambda_sd: f64,
    /// The full law (with the covariance of ln lambda and gamma).
    pub law: DragLaw,
}

/// A calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// When it was made, s since the Unix epoch.
    pub created_unix_s: u64,
    /// What it was made from.
    pub sources: Vec<Source>,
    /// The mass the laws refer to, kg.
    pub reference_mass_kg: f64,
    /// The IMU rate of the flights, Hz.
    pub sample_rate_hz: f64,
    /// Drag exponent (dimensionless), its sd, and whether it was fitted.
    pub gamma: f64,
    /// Sd of gamma.
    pub gamma_sd: f64,
    /// Fitted from flights of different mass (else given).
    pub gamma_fitted: bool,
    /// Per axis: "roll", "pitch".
    pub axes: BTreeMap<String, AxisCalibration>,
    /// The thrust channel's calibration (the curve, the voltage law, the
    /// mean point of the flights and their between-flight variance,
    /// [`crate::estimate::thrust::calibration`]), where the flights
    /// carried the motors' outputs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thrust: Option<ThrustCalibration>,
}

/// Axis names in pipeline order.
pub const AXES: [&str; 2] = ["roll", "pitch"];

impl Calibration {
    /// The laws of the calibrated axes in pipeline order (roll, then
    /// pitch); [`Calibration::axis_indices`] says which axes they are.
    pub fn laws(&self) -> Vec<DragLaw> {
        AXES.iter()
            .filter_map(|a| self.axes.get(*a).map(|c| c.law))
            .collect()
    }

    /// The calibrated axes as indices into [`AXES`] (0 roll, 1 pitch), in
    /// the order of [`Calibration::laws`]: a flight that estimated only
    /// its pitch calibrates only the pitch.
    pub fn axis_indices(&self) -> Vec<usize> {
        (0..AXES.len())
            .filter(|&i| self.axes.contains_key(AXES[i]))
            .collect()
    }

    /// Reads and checks a calibration file.
    pub fn load(path: &Path) -> Result<Self, CalibrationError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| CalibrationError::Io {
            path: p.clone(),
            source,
        })?;
        let cal: Self = serde_json::from_str(&text).map_err(|e| CalibrationError::Format {
            path: p.clone(),
            reason: e.to_string(),
        })?;
        let bad = |reason: String| CalibrationError::Format {
            path: p.clone(),
            reason,
        };
        if cal.format != FORMAT || cal.version != VERSION {
            return Err(bad(format!(
                "format {} version {} (this build: {FORMAT} {VERSION})",
                cal.format, cal.version
            )));
        }
        if cal.axis_indices().is_empty() {
            return Err(bad("no roll or pitch axis".into()));
        }
        for (name, a) in &cal.axes {
            let l = a.law;
            if !(l.lambda_ref.is_finite()
                && l.lambda_ref > 0.0
                && l.m_ref.is_finite()
                && l.m_ref > 0.0
                && crate::drag_law::check_gamma(l.gamma).is_ok())
            {
                return Err(bad(format!(
                    "axis {name}: lambda {} N s/m at {} kg with drag exponent {}: lambda and the mass must be positive, the exponent in {}",
                    l.lambda_ref,
                    l.m_ref,
                    l.gamma,
                    crate::drag_law::GAMMA_RANGE
                )));
            }
        }
        if let Some(t) = &cal.thrust
            && !(t.mass_kg.is_finite()
                && t.mass_kg > 0.0
                && t.mean_var.is_finite()
                && t.mean_var >= 0.0
                && t.between_var.is_finite()
                && t.between_var >= 0.0
                && t.flights > 0)
        {
            return Err(bad(format!(
                "thrust: mass {} kg, variances {} and {}, {} flights: the mass must be positive, the variances finite and not negative, a flight at least",
                t.mass_kg, t.mean_var, t.between_var, t.flights
            )));
        }
        Ok(cal)
    }

    /// Writes atomically: a temporary file beside `path`, fsync, rename, fsync the directory.
    pub fn save(&self, path: &Path) -> Result<(), CalibrationError> {
        let p = path.display().to_string();
        let io = |source| CalibrationError::Io {
            path: p.clone(),
            source,
        };
        let dir = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = dir.join(format!(".{name}.tmp.{}", std::process::id()));
        let text = serde_json::to_string_pretty(self).map_err(|e| io(std::io::Error::other(e)))?;
        let result = (|| {
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(text.as_bytes())?;
            f.write_all(b"\n")?;
            f.sync_all()?;
            std::fs::rename(&tmp, path)?;
            std::fs::File::open(dir)?.sync_all()
        })();
        if result.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        result.map_err(io)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drag_law::ReferenceFlight;

    fn sample() -> Calibration {
        let law = DragLaw::from_one(
            ReferenceFlight {
                mass: 0.455,
                a: 0.79,
                var_a: 1e-4,
            },
            0.0,
        )
        .unwrap();
        Calibration {
            format: FORMAT.into(),
            version: VERSION,
            created_unix_s: 1,
            sources: vec![],
            reference_mass_kg: 0.455,
            sample_rate_hz: 200.0,
            gamma: 0.0,
            gamma_sd: 0.0,
            gamma_fitted: false,
            axes: [(
                "roll".to_string(),
                AxisCalibration {
                    lambda_ns_m: law.lambda_ref,
                    lambda_sd: 0.004,
                    law,
                },
            )]
            .into(),
            thrust: None,
        }
    }

    #[test]
    fn save_then_load_round_trips_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("massest-cal-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("calibration.json");
        sample().save(&path).unwrap();
        assert_eq!(Calibration::load(&path).unwrap(), sample());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::write(&path, "{\"format\": \"other\"}").unwrap();
        assert!(matches!(
            Calibration::load(&path),
            Err(CalibrationError::Format { .. })
        ));
        assert!(matches!(
            Calibration::load(&dir.join("missing.json")),
            Err(CalibrationError::Io { .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// GIVEN a calibration of the pitch alone (a flight whose roll gave
    /// nothing) WHEN saved and loaded THEN it loads, with one law, on
    /// axis 1; one with no axis is refused.
    #[test]
    fn a_calibration_of_one_axis_loads_and_says_which() {
        let dir = std::env::temp_dir().join(format!("massest-cal1-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("calibration.json");
        let mut pitch = sample();
        let roll = pitch.axes.remove("roll").unwrap();
        let law = roll.law;
        pitch.axes.insert("pitch".into(), roll);
        pitch.save(&path).unwrap();
        let loaded = Calibration::load(&path).unwrap();
        assert_eq!(loaded.axis_indices(), vec![1]);
        assert_eq!(loaded.laws(), vec![law]);
        assert_eq!(sample().axis_indices(), vec![0]);
        let mut none = sample();
        none.axes.clear();
        none.save(&path).unwrap();
        assert!(matches!(
            Calibration::load(&path),
            Err(CalibrationError::Format { .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
