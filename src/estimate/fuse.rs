//! Fusion of independent estimates by their variances (roll and pitch
//! axes, segments of a calibration flight, the drag exponent of each axis).

use crate::drag_law::MassEstimate;

/// A value with its variance (a ratio, an exponent: anything but a mass,
/// which is a [`MassEstimate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gaussian {
    /// The value.
    pub mean: f64,
    /// Its variance.
    pub var: f64,
}

impl Gaussian {
    /// A value and its variance.
    pub fn new(mean: f64, var: f64) -> Self {
        Self { mean, var }
    }

    /// Standard deviation.
    pub fn sd(&self) -> f64 {
        self.var.max(0.0).sqrt()
    }
}

/// An estimate [`fuse`] can weigh: a value and its variance.
pub trait Weighted: Copy {
    /// The value.
    fn value(&self) -> f64;
    /// Its variance.
    fn variance(&self) -> f64;
    /// An estimate of the same kind.
    fn from_parts(value: f64, variance: f64) -> Self;
}

impl Weighted for Gaussian {
    fn value(&self) -> f64 {
        self.mean
    }
    fn variance(&self) -> f64 {
        self.var
    }
    fn from_parts(value: f64, variance: f64) -> Self {
        Self::new(value, variance)
    }
}

impl Weighted for MassEstimate {
    fn value(&self) -> f64 {
        self.mass
    }
    fn variance(&self) -> f64 {
        self.var
    }
    fn from_parts(value: f64, variance: f64) -> Self {
        Self {
            mass: value,
            var: variance,
        }
    }
}

/// The inverse-variance weighted mean of independent estimates; `None`
/// when no estimate has a finite value and a finite positive variance.
pub fn fuse<T: Weighted>(estimates: &[T]) -> Option<T> {
    let (mut w, mut wm) = (0.0, 0.0);
    for e in estimates {
        let (m, v) = (e.value(), e.variance());
        if v.is_finite() && v > 0.0 && m.is_finite() {
            w += 1.0 / v;
            wm += m / v;
        }
    }
    (w > 0.0).then(|| T::from_parts(wm / w, 1.0 / w))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_variances_average_and_halve() {
        let f = fuse(&[Gaussian::new(0.5, 1e-4), Gaussian::new(0.6, 1e-4)]).unwrap();
        assert!((f.mean - 0.55).abs() < 1e-12 && (f.var - 0.5e-4).abs() < 1e-15);
    }

    #[test]
    fn masses_fuse_as_masses() {
        let m = |mass| MassEstimate { mass, var: 4e-4 };
        let f = fuse(&[m(0.4), m(0.5), m(0.6)]).unwrap();
        assert!((f.mass - 0.5).abs() < 1e-12 && (f.var - 4e-4 / 3.0).abs() < 1e-15);
    }

    #[test]
    fn invalid_estimates_are_ignored() {
        let good = Gaussian::new(0.5, 1e-4);
        let bad = Gaussian::new(f64::NAN, 1e-4);
        let zero = Gaussian::new(0.5, 0.0);
        assert_eq!(fuse(&[good, bad, zero]), Some(good));
        assert_eq!(fuse(&[bad]), None);
    }
}
