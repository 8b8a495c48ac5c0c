//! The relative mass track: each block's mass against a reference (the
//! segment's first regime, or a calibration flight), with its sd.
//!
//! With `y = beta x1 + p x2 - z` ([`super::curve_fit`]) and the
//! reference's mean point `R` (its blocks' means of `x1, x2, z`, over `n_R`
//! blocks),
//!
//! ```text
//! ln(m_b / m_ref) = y(P_b) - y(R)
//! Var             = s^2 + V(n_R) + g' Cov(beta, p) g,    g = P_b - R
//! ```
//!
//! (`s`, `V` the blocks' AR(1) scale and the variance of a mean,
//! [`super::noise`]), and the mass ratio is `exp` of it, its sd by the
//! delta method (`sd(m) = m sd(ln m)`). A regime's level (the mean of its
//! blocks) takes `V(n)` for `s^2`. Against a calibration flight of known
//! mass `m_cal`, `ln m_b = ln m_cal + y(P_b) - y(R_cal)`, with the
//! calibration's variance of its mean for `V(n_R)`.

use super::curve_fit::{CurveParams, Moments, Point};
use super::noise::BlockNoise;
use crate::estimate::fuse::Gaussian;

/// The log mass ratio of a point against a reference point.
///
/// `own_var` is the point's own variance (`s^2` for a block, `V(n)` for a
/// regime's level), `ref_var` the reference's.
pub fn log_ratio(
    params: &CurveParams,
    p: &Point,
    own_var: f64,
    r: &Point,
    ref_var: f64,
) -> Gaussian {
    Gaussian::new(
        params.y(p) - params.y(r),
        own_var + ref_var + params.var_of_difference(p, r),
    )
}

/// A block against a reference regime's blocks.
pub fn block_ratio(
    params: &CurveParams,
    noise: &BlockNoise,
    p: &Point,
    reference: &Moments,
) -> Gaussian {
    let ref_var = noise.var_of_mean(reference.count());
    log_ratio(params, p, noise.sd * noise.sd, &reference.mean(), ref_var)
}

/// A regime's level against a reference regime's.
pub fn level_ratio(
    params: &CurveParams,
    noise: &BlockNoise,
    level: &Moments,
    reference: &Moments,
) -> Gaussian {
    log_ratio(
        params,
        &level.mean(),
        noise.var_of_mean(level.count()),
        &reference.mean(),
        noise.var_of_mean(reference.count()),
    )
}

/// A log ratio as a ratio, with the delta method's variance.
pub fn ratio_of_log(g: Gaussian) -> Gaussian {
    let m = g.mean.exp();
    Gaussian::new(m, m * m * g.var)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_block_against_its_reference() {
        // GIVEN a reference of 20 blocks at y = 0 and a block at y = ln 1.1
        let params = CurveParams {
            beta: 1.0,
            exponent: 1.0,
            inflow: 0.0,
            var: [0.01, 0.0, 0.0],
        };
        let mut r = Moments::default();
        for _ in 0..20 {
            r.add(Point {
                x1: -1.0,
                x2: 0.0,
                x3: 0.0,
                z: -1.0,
            });
        }
        let p = Point {
            x1: -1.0 + 1.1f64.ln(),
            x2: 0.0,
            x3: 0.0,
            z: -1.0,
        };
        let noise = BlockNoise { sd: 0.02, rho: 0.0 };
        let g = block_ratio(&params, &noise, &p, &r);
        // THEN the ratio is 1.1, its variance the block's, the reference's and beta's
        assert!((ratio_of_log(g).mean - 1.1).abs() < 1e-12);
        let want = 0.0004 + 0.0004 / 20.0 + 0.01 * 1.1f64.ln().powi(2);
        assert!((g.var - want).abs() < 1e-12);
    }
}
