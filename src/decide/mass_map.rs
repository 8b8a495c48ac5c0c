//! Ratios to masses: the calibrated drag law of each axis and the fusion
//! over axes, for the segment IV, the EKF and a change.
//!
//! Each axis's law ([`crate::drag_law`]) gives, with `k = 1 / (1 - gamma)`
//! (gamma the drag exponent, `lambda ~ m^gamma`),
//!
//! ```text
//! m = m_ref (a_ref / a)^k,        d ln m / d ln a = -k
//! ```
//!
//! and its variance from the ratio's and the calibration's (the law's own
//! delta method). The axes are fused by inverse variance
//! ([`crate::estimate::fuse`]): the IV mass over the segment's ratios, the
//! EKF mass over each filter's `a` and `P_aa`.
//!
//! A change `dm = m_after - m_before` on one axis has, by the delta method
//! on `d m / d a = -k m / a`,
//!
//! ```text
//! V(dm) = (k m_before sd(a_before) / a_before)^2 + (k m_after sd(a_after) / a_after)^2
//! ```
//!
//! from the ratios alone: the calibration's uncertainty moves both masses
//! alike and nearly cancels in the difference. Changes are fused over axes
//! by the same inverse variance.
//!
//! Where a thrust calibration makes the thrust channel absolute
//! ([`crate::estimate::thrust::calibration`]), its mass of the same stretch
//! of flight is other data with independent errors (the motors' command
//! against the drag's response to tilt), fused with the drag channel's by
//! the same inverse variance:
//!
//! ```text
//! m = (m_d / V_d + m_t / V_t) / (1 / V_d + 1 / V_t),   V(m) = 1 / (1 / V_d + 1 / V_t)
//! ```

use crate::drag_law::{DragLaw, MassEstimate};
use crate::error::{EstimateError, Result};
use crate::estimate::ekf::Ekf;
use crate::estimate::fuse::{Gaussian, fuse};
use crate::estimate::segment_solve::RunRatio;

/// The calibrated drag laws, one per axis, or none (ratios only).
#[derive(Debug, Clone)]
pub struct MassMap {
    laws: Option<Vec<DragLaw>>,
}

impl MassMap {
    /// The map of one law per axis over `axes` axes (one or two; None: no
    /// calibration, no masses).
    pub fn new(laws: Option<Vec<DragLaw>>, axes: usize) -> Result<Self> {
        if axes == 0 || axes > 2 || laws.as_ref().is_some_and(|l| l.len() != axes) {
            return Err(EstimateError::InvalidArgument(format!(
                "{axes} axes with {} drag laws",
                laws.as_ref().map_or(0, |l| l.len())
            )));
        }
        Ok(Self { laws })
    }

    /// The calibrated drag laws, if any.
    pub fn laws(&self) -> Option<&[DragLaw]> {
        self.laws.as_deref()
    }

    /// True with a calibration.
    pub fn calibrated(&self) -> bool {
        self.laws.is_some()
    }

    /// How far `m` is above the calibration's reference mass (the first
    /// axis's), kg.
    pub fn above_reference(&self, m: MassEstimate) -> Option<f64> {
        self.laws.as_ref().map(|l| m.mass - l[0].m_ref)
    }

    /// Where axis `i`'s EKF starts: the ratio at the reference mass, or 1
    /// without a calibration.
    pub fn start_ratio(&self, i: usize) -> f64 {
        self.laws
            .as_ref()
            .and_then(|l| l.get(i))
            .map_or(1.0, |l| l.ratio_at(l.m_ref))
    }

    /// The segment IV's mass, fused over axes.
    pub fn fused(&self, ratios: &[Option<RunRatio>]) -> Option<MassEstimate> {
        self.fuse_axes(ratios.iter().map(|r| r.as_ref().map(|r| (r.a, r.var))))
    }

    /// The mass of per-axis ratios with their variances (a span's pooled
    /// ratios, [`super::pooled_segments`]), fused over axes: each through
    /// its law exactly as one segment's ratio is.
    pub fn fused_gaussians(&self, ratios: &[Option<Gaussian>]) -> Option<MassEstimate> {
        self.fuse_axes(ratios.iter().map(|r| r.map(|r| (r.mean, r.var))))
    }

    /// The EKFs' mass, fused over axes.
    pub fn ekf(&self, ekfs: &[Ekf]) -> Option<MassEstimate> {
        self.fuse_axes(ekfs.iter().map(|e| Some((e.a(), e.var_a()))))
    }

    /// Each axis's `(ratio, variance)` through its law, fused over axes.
    fn fuse_axes(&self, ratios: impl Iterator<Item = Option<(f64, f64)>>) -> Option<MassEstimate> {
        let laws = self.laws.as_ref()?;
        let masses: Vec<MassEstimate> = laws
            .iter()
            .zip(ratios)
            .filter_map(|(law, r)| r.and_then(|(a, var)| law.mass(a, var).ok()))
            .collect();
        fuse(&masses)
    }

    /// The drag channel's mass `drag` fused with the thrust channel's
    /// absolute mass `thrust` of the same stretch (module docs); either
    /// alone where the other is missing.
    pub fn with_thrust(
        drag: Option<MassEstimate>,
        thrust: Option<MassEstimate>,
    ) -> Option<MassEstimate> {
        match (drag, thrust) {
            (Some(d), Some(t)) => fuse(&[d, t]).or(Some(d)),
            // one of them as it is (no rounding through the fusion: a
            // flight without a thrust calibration decides as before)
            (d, t) => d.or(t),
        }
    }

    /// The mass change between two sets of per-axis ratios and its
    /// variance `V(dm)` (module docs), fused over the axes that have both.
    pub fn change(
        &self,
        before: &[Option<Gaussian>],
        after: &[Option<Gaussian>],
    ) -> Option<MassEstimate> {
        let laws = self.laws.as_ref()?;
        let mut deltas = Vec::new();
        for ((law, b), a) in laws.iter().zip(before).zip(after) {
            let (Some(b), Some(a)) = (b, a) else { continue };
            let (Ok(mb), Ok(ma)) = (law.mass(b.mean, 0.0), law.mass(a.mean, 0.0)) else {
                continue;
            };
            let k = 1.0 / (1.0 - law.gamma);
            let var =
                (k * mb.mass * b.sd() / b.mean).powi(2) + (k * ma.mass * a.sd() / a.mean).powi(2);
            deltas.push(MassEstimate {
                mass: ma.mass - mb.mass,
                var,
            });
        }
        fuse(&deltas)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drag_law::ReferenceFlight;

    fn map(gamma: f64) -> MassMap {
        let flight = ReferenceFlight {
            mass: 0.455,
            a: 0.8,
            var_a: 1e-6,
        };
        MassMap::new(Some(vec![DragLaw::from_one(flight, gamma).unwrap()]), 1).unwrap()
    }

    /// GIVEN a drag exponent of 0.5 (`k = 2`) WHEN a change's variance is
    /// taken THEN it is the delta method's with the law's own slope
    /// `d m / d a`, taken here by central differences.
    #[test]
    fn change_variance_is_the_delta_method_of_the_law() {
        let m = map(0.5);
        let law = &m.laws().unwrap()[0];
        let (b, a) = (Gaussian::new(0.8, 4e-6), Gaussian::new(0.7, 9e-6));
        let d = m.change(&[Some(b)], &[Some(a)]).unwrap();
        let mass = |x: f64| law.mass(x, 0.0).unwrap().mass;
        let slope = |x: f64| (mass(x + 1e-6) - mass(x - 1e-6)) / 2e-6;
        let want = (slope(b.mean) * b.sd()).powi(2) + (slope(a.mean) * a.sd()).powi(2);
        assert!((d.mass - (mass(0.7) - mass(0.8))).abs() < 1e-12, "{d:?}");
        assert!((d.var - want).abs() < 1e-6 * want, "{} vs {want}", d.var);
    }

    /// GIVEN a drag mass and a thrust mass of the same stretch THEN the
    /// fused mass is the inverse-variance one; GIVEN one THEN that one.
    #[test]
    fn the_thrust_mass_fuses_by_inverse_variance() {
        let d = MassEstimate {
            mass: 0.50,
            var: 4e-4,
        };
        let t = MassEstimate {
            mass: 0.46,
            var: 1e-4,
        };
        let f = MassMap::with_thrust(Some(d), Some(t)).unwrap();
        assert!((f.mass - (0.50 / 4e-4 + 0.46 / 1e-4) / (1.0 / 4e-4 + 1.0 / 1e-4)).abs() < 1e-12);
        assert!((f.var - 1.0 / (1.0 / 4e-4 + 1.0 / 1e-4)).abs() < 1e-15);
        assert_eq!(MassMap::with_thrust(Some(d), None), Some(d));
        assert_eq!(MassMap::with_thrust(None, Some(t)), Some(t));
        assert_eq!(MassMap::with_thrust(None, None), None);
    }

    /// GIVEN no calibration THEN no masses; GIVEN laws that do not match
    /// the axes THEN an error.
    #[test]
    fn masses_need_one_law_per_axis() {
        let none = MassMap::new(None, 2).unwrap();
        let r = [Some(Gaussian::new(0.8, 1e-6))];
        assert!(none.change(&r, &r).is_none() && !none.calibrated());
        assert!(MassMap::new(map(0.0).laws.clone(), 2).is_err());
        assert!(MassMap::new(None, 3).is_err());
    }
}
