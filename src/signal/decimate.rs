//! Decimation of a flight's series to a lower log rate, with or without
//! an anti-alias filter: what an autopilot does when it logs its IMU at
//! 25 Hz while sensing and controlling at hundreds of hertz.
//!
//! With factor `R`, sample `k` of the logged series is
//!
//! ```text
//! averaged:  y[k] = (1/R) sum_{j=0}^{R-1} x[kR + R-1 - j]     (a boxcar over
//!            the R fast samples the logged one stands for: its first zero
//!            is at the log rate, so nothing within the fast rate's band
//!            folds onto 0 Hz, and white noise drops by sqrt(R))
//! plain:     y[k] = x[kR + R-1]                                (the last fast
//!            sample: every frequency folds into [0, f_log/2])
//! ```
//!
//! The gyro and the accelerometer get the same filter, so their linear
//! relation (the drag) is kept; the pilot's reference is an instrument
//! (exogenous) and is taken as the autopilot holds it, the latest value.

use crate::sample::AxisSeries;

/// How the fast samples become one logged sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Decimation {
    /// The mean of the `R` fast samples (an anti-alias boxcar).
    Averaged,
    /// The last of the `R` fast samples (no anti-alias filter).
    Plain,
}

/// `x` decimated by `factor` (a trailing part shorter than `factor` is
/// dropped; `factor` 0 is taken as 1).
pub fn decimate(x: &[f64], factor: usize, how: Decimation) -> Vec<f64> {
    let r = factor.max(1);
    x.chunks_exact(r)
        .map(|c| match how {
            Decimation::Averaged => c.iter().sum::<f64>() / r as f64,
            Decimation::Plain => c[r - 1],
        })
        .collect()
}

/// An axis decimated by `factor`: gyro and accelerometer by `how`, the
/// reference as held (the last fast value).
pub fn decimate_axis(a: &AxisSeries, factor: usize, how: Decimation) -> AxisSeries {
    AxisSeries {
        gyro: decimate(&a.gyro, factor, how),
        accel: decimate(&a.accel, factor, how),
        reference: decimate(&a.reference, factor, Decimation::Plain),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// GIVEN a tone at the fast rate's quarter (50 Hz at 200 Hz) WHEN
    /// decimated by 8 (to 25 Hz) THEN the boxcar removes it and plain
    /// decimation folds it onto a constant.
    #[test]
    fn a_boxcar_removes_what_plain_decimation_folds_onto_zero_hertz() {
        let x: Vec<f64> = (0..800)
            .map(|k| (2.0 * std::f64::consts::PI * 50.0 * k as f64 / 200.0 + 0.3).sin())
            .collect();
        let avg = decimate(&x, 8, Decimation::Averaged);
        let plain = decimate(&x, 8, Decimation::Plain);
        assert_eq!((avg.len(), plain.len()), (100, 100));
        assert!(avg.iter().all(|v| v.abs() < 1e-12));
        let mean = plain.iter().sum::<f64>() / 100.0;
        assert!(mean.abs() > 0.5, "folded onto 0 Hz: {mean}");
    }

    #[test]
    fn a_trailing_part_is_dropped_and_factor_one_is_the_identity() {
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(decimate(&x, 2, Decimation::Averaged), vec![1.5, 3.5]);
        assert_eq!(decimate(&x, 2, Decimation::Plain), vec![2.0, 4.0]);
        assert_eq!(decimate(&x, 1, Decimation::Averaged), x.to_vec());
        assert_eq!(decimate(&x, 0, Decimation::Plain), x.to_vec());
    }
}
