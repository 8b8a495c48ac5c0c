//! The data one estimator axis works on.
//!
//! Everything the estimators see is in SI units and in the paper's sign
//! convention: `gyro` is the body rate that drives the axis (rad/s), `accel`
//! the specific force it produces (`a_y = a v`, m/s^2), `reference` the
//! pilot's attitude command (rad). On FRD axes (ArduPilot, PX4) the roll
//! axis is `(gyro x, -accel y)` and the pitch axis `(gyro y, +accel x)`.

use crate::error::{EstimateError, Result, ensure_finite};

/// One sample of one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisSample {
    /// Body rate, rad/s.
    pub gyro: f64,
    /// Specific force, paper sign, m/s^2.
    pub accel: f64,
    /// Pilot reference, rad or normalised stick.
    pub reference: f64,
}

/// One axis of a flight, uniformly sampled.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AxisSeries {
    /// Body rate driving the axis, rad/s.
    pub gyro: Vec<f64>,
    /// Specific force along the axis, paper sign, m/s^2.
    pub accel: Vec<f64>,
    /// Pilot's attitude reference, rad.
    pub reference: Vec<f64>,
}

/// A borrowed window of an [`AxisSeries`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisView<'a> {
    /// Body rate driving the axis, rad/s.
    pub gyro: &'a [f64],
    /// Specific force along the axis, paper sign, m/s^2.
    pub accel: &'a [f64],
    /// Pilot's attitude reference, rad.
    pub reference: &'a [f64],
}

impl AxisSeries {
    /// Appends one sample.
    pub fn push(&mut self, s: AxisSample) {
        self.gyro.push(s.gyro);
        self.accel.push(s.accel);
        self.reference.push(s.reference);
    }

    /// The whole series as a view.
    pub fn view(&self) -> AxisView<'_> {
        self.window(0, self.len())
    }

    /// Samples `start..end` (clamped to the series).
    pub fn window(&self, start: usize, end: usize) -> AxisView<'_> {
        let end = end.min(self.len());
        let start = start.min(end);
        AxisView {
            gyro: &self.gyro[start..end],
            accel: &self.accel[start..end],
            reference: &self.reference[start..end],
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.gyro.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.gyro.is_empty()
    }
}

impl AxisView<'_> {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.gyro.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.gyro.is_empty()
    }

    /// Checks equal lengths, a minimum length and finite values.
    pub fn validate(&self, min_len: usize) -> Result<()> {
        let n = self.gyro.len();
        if self.accel.len() != n || self.reference.len() != n {
            return Err(EstimateError::LengthMismatch(format!(
                "gyro {n}, accel {}, reference {}",
                self.accel.len(),
                self.reference.len()
            )));
        }
        if n < min_len {
            return Err(EstimateError::TooShort {
                needed: min_len,
                got: n,
            });
        }
        ensure_finite(self.gyro, "gyro")?;
        ensure_finite(self.accel, "accel")?;
        ensure_finite(self.reference, "reference")
    }
}
