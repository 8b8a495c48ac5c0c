//! Calibration from logs of flights of known mass, beside replay: each
//! log is read through the same path as a replay and fed to the estimator
//! driver as one calibration flight; the capture and the fit are
//! [`crate::calibrate`]'s.

use crate::calibrate::{CalibrateConfig, CalibrateError, Capture, FlightRatios, from_ratios};
use crate::calibration::Calibration;
use crate::driver::{Driver, DriverConfig};
use crate::ingest::read_log;
use crate::sample::{Control, Input};
use std::io::Read;

/// One log's capture: the driver fed with the log, the whole file a
/// calibration flight at `mass`.
fn flight_ratios<R: Read>(
    file: &str,
    mass: f64,
    r: R,
    cfg: &CalibrateConfig,
    driver: &DriverConfig,
) -> Result<FlightRatios, CalibrateError> {
    let mut d = Driver::new(driver.clone(), None);
    d.feed(Input::Control(Control::CalibrationStart {
        mass_kg: mass,
        until_disarmed: false,
    }));
    // log time minus sensor time, to name a change in log time
    let mut to_log = 0.0;
    let stats = read_log(r, &cfg.reader, |input| {
        if let Input::Sample(s) = &input {
            to_log = s.t_s - s.sensor_s;
        }
        d.feed(input);
    })
    .map_err(|source| CalibrateError::Io {
        file: file.into(),
        source,
    })?;
    // the driver ran the segment estimator over the flight: a calibration
    // flight must keep one mass
    if let Some(c) = d.pipeline().and_then(|p| p.changes().first()) {
        return Err(CalibrateError::Unusable {
            file: file.into(),
            reason: format!(
                "the mass changes at {:.1} s of the log (the drag-to-mass ratio by {:+.0} %): a calibration flight must keep one known mass; cut the log before the change or fly it again",
                c.t_s + to_log,
                100.0 * c.rel_change.mean
            ),
        });
    }
    let capture = d.take_capture().unwrap_or_else(|| Capture::new(mass));
    if capture.samples() == 0 {
        let reason = match stats.imu_rate_hz {
            None => "no IMU stream from the vehicle".to_string(),
            Some(hz) if hz < cfg.reader.min_rate_hz => {
                format!(
                    "IMU at {hz:.1} Hz: too slow to estimate (needs {:.0} Hz)",
                    cfg.reader.min_rate_hz
                )
            }
            Some(_) => "no armed flight with a pilot reference".to_string(),
        };
        return Err(CalibrateError::Unusable {
            file: file.into(),
            reason,
        });
    }
    capture.ratios(file, cfg)
}

/// Makes a calibration from `(file name, known mass kg, reader)` flights,
/// each read through the driver as a replay reads it.
pub fn calibrate<R: Read>(
    flights: Vec<(String, f64, R)>,
    cfg: &CalibrateConfig,
    driver: &DriverConfig,
    now_unix_s: u64,
) -> Result<Calibration, CalibrateError> {
    let mut ratios = Vec::new();
    for (file, mass, r) in flights {
        ratios.push(flight_ratios(&file, mass, r, cfg, driver)?);
    }
    from_ratios(ratios, cfg, now_unix_s)
}
