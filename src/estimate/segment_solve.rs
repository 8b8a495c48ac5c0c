//! The IV over a run of blocks: a small solve on summed
//! [`BlockSums`], the ratio by eq. 10/11, and each block's influence on it.
//!
//! For a run with summed moments `M = Z'X`, `s = Z'y`, `G = Z'Z` the
//! extended IV is `theta = K s`, `K = (M' G^-1 M)^-1 M' G^-1` (paper eq. 20
//! with `Q = (Z'Z)^-1`). The moment residual of block `b` at the run's
//! estimate is `g_b = s_b - M_b theta`; `sum_b g_b` is annihilated by `K`.
//! The projection of eq. 10 is locally linear, `a = a0 + w'(psi - psi(a0))`
//! with `w = P^-1 J / (J' P^-1 J)`, `J = d psi / d a`, so block `b` moves the
//! run's ratio by its *influence* `h_b = w' K_psi g_b`, and its share of the
//! information on `a` is `i_b = w' K_psi M_b,psi J` (`sum_b i_b = 1`). These
//! two scalar series are all the change scan needs ([`super::change`]).
//!
//! Three variances of `a`, the stated one being their largest:
//!
//! - the *sandwich* with the blocks as clusters, `sum_b h_b^2`
//!   (`= w' K (sum_b g_b g_b') K' w`): residual colour within a block is
//!   accounted for without a model;
//! - the *empirical* variance from the blocks' own scatter with the
//!   correlation between neighbouring blocks (Bartlett weights over
//!   `hac_lags` blocks): the slow wander of a model that does not hold
//!   exactly (drag that varies with thrust, wind) shows up here;
//! - the *model-based* variance, the white-noise IV covariance
//!   `sigma^2 (M' G^-1 M)^-1` scaled by `kappa`, the ratio of the sandwich
//!   to it measured on a long stretch of the same flight. It holds for
//!   runs too short for either estimate from blocks (a few seconds after a
//!   change).
//!
//! Both block-based estimates carry the small-sample factor `B / (B - 1)`.

use super::block_dots::block_dots;
use super::blocks::{BlockSums, CONST_IDX, IC_IDX, PACKED, X_IDX, Y_IDX, Z_IDX, packed};
use crate::error::{EstimateError, Result};
use crate::model::{LateralModel, psi_to_theta};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// The packed index of `(i, j)` in either order.
fn packed_index(i: usize, j: usize) -> usize {
    if i <= j { packed(i, j) } else { packed(j, i) }
}

/// What a run solve needs besides the blocks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    /// Model a constant (the bias-robust IV).
    pub bias_term: bool,
    /// Life energy of an initial-condition column ([`super::blocks::initial_condition_energy`]).
    pub ic_energy: f64,
    /// Neighbouring blocks in the empirical variance.
    pub hac_lags: usize,
    /// Ratio of the sandwich to the white-noise variance on this axis, when known.
    pub kappa: Option<f64>,
}

/// The linear IV solution over a run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunFit {
    /// Instrument columns used.
    pub z: Vec<usize>,
    /// Regressor columns used (the three of psi first).
    pub x: Vec<usize>,
    /// Coefficients, in the order of `x`.
    pub theta: DVector<f64>,
    /// `theta = K s`, in original units (`x.len()` by `z.len()`).
    pub k: DMatrix<f64>,
    /// Variance of the filtered equation error.
    pub residual_var: f64,
    /// The white-noise covariance of psi.
    pub white_cov_psi: Matrix3<f64>,
    /// Rows in the run.
    pub rows: u32,
}

impl RunFit {
    /// The estimated `psi`.
    pub fn psi(&self) -> Vector3<f64> {
        Vector3::new(self.theta[0], self.theta[1], self.theta[2])
    }
}

/// Which columns a run uses: an initial-condition column only where it
/// carries energy in the run (near the pass start), the constant only
/// for the bias-robust IV.
fn active(sum: &BlockSums, opts: &RunOptions) -> (Vec<usize>, Vec<usize>) {
    let keep = |c: usize| {
        if IC_IDX.contains(&c) {
            sum.get(c, c) > 1e-8 * opts.ic_energy
        } else {
            c != CONST_IDX || opts.bias_term
        }
    };
    let z = Z_IDX.iter().copied().filter(|c| keep(*c)).collect();
    let x = X_IDX.iter().copied().filter(|c| keep(*c)).collect();
    (z, x)
}

fn scales(sum: &BlockSums, cols: &[usize]) -> Result<Vec<f64>> {
    cols.iter()
        .map(|c| {
            let s = sum.get(*c, *c).sqrt();
            if s.is_finite() && s > 0.0 {
                Ok(s)
            } else {
                Err(EstimateError::NoExcitation("an all-zero column".into()))
            }
        })
        .collect()
}

/// The residual variance of `y ~ X theta` from the Gram alone:
/// `(y'y - 2 theta'X'y + theta'X'X theta) / (rows - columns)`.
fn residual_var(sum: &BlockSums, x: &[usize], theta: &DVector<f64>) -> f64 {
    let xy = sum.vector(x, Y_IDX);
    let xx = sum.matrix(x, x);
    let rss = sum.get(Y_IDX, Y_IDX) - 2.0 * theta.dot(&xy) + (theta.transpose() * &xx * theta)[0];
    rss.max(0.0) / (sum.rows as usize).saturating_sub(x.len()).max(1) as f64
}

/// The extended IV over summed blocks (equilibrated, as
/// [`crate::signal::solve::instrumental_variables`]).
pub fn fit_iv(sum: &BlockSums, opts: &RunOptions) -> Result<RunFit> {
    let (z, x) = active(sum, opts);
    if (sum.rows as usize) < x.len() + 16 {
        return Err(EstimateError::TooShort {
            needed: x.len() + 16,
            got: sum.rows as usize,
        });
    }
    let (sz, sx) = (scales(sum, &z)?, scales(sum, &x)?);
    let gz = DMatrix::from_fn(z.len(), z.len(), |i, j| {
        sum.get(z[i], z[j]) / (sz[i] * sz[j])
    });
    let m = DMatrix::from_fn(z.len(), x.len(), |i, j| {
        sum.get(z[i], x[j]) / (sz[i] * sx[j])
    });
    let q = gz
        .cholesky()
        .ok_or(EstimateError::Singular("instrument covariance"))?
        .inverse();
    let mq = m.transpose() * &q;
    let chol = (&mq * &m)
        .cholesky()
        .ok_or(EstimateError::Singular("IV normal equations"))?;
    let bread = chol.inverse();
    // K in equilibrated units, then in original ones
    let ke = &bread * &mq;
    let k = DMatrix::from_fn(x.len(), z.len(), |i, j| ke[(i, j)] / (sx[i] * sz[j]));
    let s = sum.vector(&z, Y_IDX);
    let theta = &k * &s;
    let residual_var = residual_var(sum, &x, &theta);
    let white_cov_psi = Matrix3::from_fn(|i, j| residual_var * bread[(i, j)] / (sx[i] * sx[j]));
    let fit = RunFit {
        z,
        x,
        theta,
        k,
        residual_var,
        white_cov_psi,
        rows: sum.rows,
    };
    let finite =
        fit.theta.iter().chain(fit.k.iter()).all(|v| v.is_finite()) && fit.residual_var.is_finite();
    if finite {
        Ok(fit)
    } else {
        Err(EstimateError::Singular("non-finite IV solution"))
    }
}

/// Least squares on the same prefiltered columns (biased in closed loop:
/// the reference method of the paper's tables): psi and its covariance.
pub fn fit_ls(sum: &BlockSums, opts: &RunOptions) -> Result<(Vector3<f64>, Matrix3<f64>)> {
    let (_, x) = active(sum, opts);
    let sx = scales(sum, &x)?;
    let xx = DMatrix::from_fn(x.len(), x.len(), |i, j| {
        sum.get(x[i], x[j]) / (sx[i] * sx[j])
    });
    let chol = xx
        .cholesky()
        .ok_or(EstimateError::Singular("least-squares normal equations"))?;
    let r = DVector::from_fn(x.len(), |i, _| sum.get(x[i], Y_IDX) / sx[i]);
    let ce = chol.solve(&r);
    let theta = DVector::from_fn(x.len(), |i, _| ce[i] / sx[i]);
    let var = residual_var(sum, &x, &theta);
    let inv = chol.inverse();
    let cov = Matrix3::from_fn(|i, j| var * inv[(i, j)] / (sx[i] * sx[j]));
    Ok((Vector3::new(theta[0], theta[1], theta[2]), cov))
}

/// The ratio over a run of blocks, its variances and each block's share.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRatio {
    /// The ratio, 1/s.
    pub a: f64,
    /// The stated variance: the largest of the three below, 1/s^2.
    pub var: f64,
    /// Sandwich with blocks as clusters.
    pub var_sandwich: f64,
    /// Empirical, from the blocks' scatter and their neighbours.
    pub var_empirical: f64,
    /// White-noise IV variance (unscaled).
    pub var_white: f64,
    /// `kappa var_white`, when `kappa` is known.
    pub var_model: Option<f64>,
    /// Influence of each block on `a`, 1/s.
    pub influence: Vec<f64>,
    /// Each block's share of the information on `a` (sums to 1).
    pub information: Vec<f64>,
    /// Rows used.
    pub rows: u32,
    /// `psi` as fitted and the covariance eq. 10 weighted it with.
    pub psi: Vector3<f64>,
    /// That covariance.
    pub cov_psi: Matrix3<f64>,
    /// Variance of the filtered equation error.
    pub residual_var: f64,
    /// Weighted misfit of eq. 10.
    pub misfit: f64,
}

/// The stated variance: the largest of the block sandwich, the empirical
/// one and the model-based one.
fn stated_var(var_sandwich: f64, var_empirical: f64, var_model: Option<f64>) -> f64 {
    var_sandwich
        .max(var_empirical)
        .max(var_model.unwrap_or(0.0))
}

impl RunRatio {
    /// The same solve stated at another noise scale: `kappa` in place of
    /// the `solved_kappa` it was solved with (the scale of eq. 10's weight
    /// does not move the ratio, so only the model-based variance, the
    /// weighted covariance and the stated variance change).
    pub fn rescaled(mut self, solved_kappa: f64, kappa: f64) -> Self {
        let model = kappa * self.var_white;
        self.var_model = Some(model);
        self.cov_psi *= kappa / solved_kappa;
        self.var = stated_var(self.var_sandwich, self.var_empirical, Some(model));
        self
    }

    /// Standard deviation, 1/s.
    pub fn sd(&self) -> f64 {
        self.var.max(0.0).sqrt()
    }

    /// As the batch estimators report (the stated variance as `var_a`).
    pub fn as_estimate(&self) -> super::ratio::RatioEstimate {
        let m = psi_to_theta();
        let theta = m * self.psi;
        super::ratio::RatioEstimate {
            a: self.a,
            var_a: self.var,
            theta: [theta[0], theta[1], theta[2]],
            cov_theta: m * self.cov_psi * m.transpose(),
            residual_var: self.residual_var,
            misfit: self.misfit,
            samples: self.rows as usize,
        }
    }
}

/// Eq. 10/11 on a run of blocks, with the influences of the module docs.
pub fn ratio_over(
    blocks: &[BlockSums],
    model: &LateralModel,
    opts: &RunOptions,
) -> Result<RunRatio> {
    ratio_over_total(blocks, &BlockSums::total(blocks), model, opts)
}

/// [`ratio_over`] given the blocks' sum (kept running by the caller: adding
/// up a 10-minute segment every second was most of that second's work, a
/// pass over 380 kB).
pub fn ratio_over_total(
    blocks: &[BlockSums],
    total: &BlockSums,
    model: &LateralModel,
    opts: &RunOptions,
) -> Result<RunRatio> {
    let nb = blocks.len();
    if nb < 2 {
        return Err(EstimateError::TooShort { needed: 2, got: nb });
    }
    let fit = fit_iv(total, opts)?;
    let kpsi = fit.k.rows(0, 3).into_owned();
    // the weighting of eq. 10: the white-noise covariance's shape (its
    // scale does not move the optimum). The block sandwich has too few
    // degrees of freedom for a weight: with it the paper scenario's mass
    // RMSE was 2 to 3 % above the batch IV's, with this one it is equal.
    let p = fit.white_cov_psi * opts.kappa.unwrap_or(1.0);
    let ratio = model.fit_ratio(&fit.psi(), &p)?;
    let j = model.dpsi(ratio.a);
    let info = p
        .try_inverse()
        .ok_or(EstimateError::Singular("parameter covariance"))?;
    let jpj = (j.transpose() * info * j)[0];
    let w = info * j / jpj;
    let c = kpsi.transpose() * w; // one weight per instrument
    // per block h_b = c'(s_b - M_b theta) and i_b = c' M_b,psi J are linear
    // in the block's packed Gram matrix: two dot products with
    // coefficient vectors made once (a gather per product was 92 % of a
    // second's work on a 600-block segment)
    let mut alpha = [0.0; PACKED];
    let mut beta = [0.0; PACKED];
    for (i, z) in fit.z.iter().enumerate() {
        alpha[packed_index(*z, Y_IDX)] += c[i];
        for (k, x) in fit.x.iter().enumerate() {
            let at = packed_index(*z, *x);
            alpha[at] -= c[i] * fit.theta[k];
            if k < 3 {
                beta[at] += c[i] * j[k];
            }
        }
    }
    // one read of each block for both products
    let (influence, information) = block_dots(&alpha, &beta, blocks, total);
    let small = nb as f64 / (nb as f64 - 1.0);
    let (squares, hac) = hac_sums(&influence, opts.hac_lags);
    let var_sandwich = small * squares;
    let var_empirical = small * hac;
    let white_info = fit
        .white_cov_psi
        .try_inverse()
        .ok_or(EstimateError::Singular("white covariance"))?;
    let var_white = 1.0 / (j.transpose() * white_info * j)[0];
    let var_model = opts.kappa.map(|k| k * var_white);
    let var = stated_var(var_sandwich, var_empirical, var_model);
    if !(var.is_finite() && var > 0.0 && ratio.a.is_finite()) {
        return Err(EstimateError::Singular("ratio variance"));
    }
    Ok(RunRatio {
        a: ratio.a,
        var,
        var_sandwich,
        var_empirical,
        var_white,
        var_model,
        influence,
        information,
        rows: total.rows,
        psi: fit.psi(),
        cov_psi: p,
        residual_var: fit.residual_var,
        misfit: ratio.misfit,
    })
}

/// `sum_b h_b^2 + 2 sum_l (1 - l / (L + 1)) sum_b h_b h_{b+l}`, never below
/// zero.
pub fn bartlett(h: &[f64], lags: usize) -> f64 {
    let mut v: f64 = h.iter().map(|x| x * x).sum();
    for l in 1..=lags.min(h.len().saturating_sub(1)) {
        let wl = 1.0 - l as f64 / (lags as f64 + 1.0);
        let cross: f64 = h.iter().zip(&h[l..]).map(|(a, b)| a * b).sum();
        v += 2.0 * wl * cross;
    }
    v.max(0.0)
}

/// Lags [`hac_sums`] sums side by side.
const LAG_GROUP: usize = 4;

/// `(sum_b h_b^2, bartlett(h, lags))`, bit for bit: every lag's products
/// added in the same order (increasing `b`, from the start of
/// `Iterator::sum`) into its own sum, four lags side by side over one pass
/// of `h`. Lag by lag, each sum was a chain of dependent adds as long as
/// the segment (eleven of 600 on the cap), waiting on each other.
pub fn hac_sums(h: &[f64], lags: usize) -> (f64, f64) {
    let n = h.len();
    let m = lags.min(n.saturating_sub(1));
    let mut sums = vec![-0.0f64; m + 1];
    for l0 in (0..=m).step_by(LAG_GROUP) {
        // every lag of the group reaches inside `h` for `b < main`
        let main = n.saturating_sub(l0 + LAG_GROUP - 1);
        let mut acc = [-0.0f64; LAG_GROUP];
        // `h_b` and `h_{b+l0..b+l0+4}`: `main` windows, no index to check
        for (x, ahead) in h[..main].iter().zip(h[l0..].windows(LAG_GROUP)) {
            for k in 0..LAG_GROUP {
                acc[k] += x * ahead[k];
            }
        }
        for (k, s) in acc.iter().enumerate().take(m + 1 - l0) {
            let l = l0 + k;
            let mut s = *s;
            for b in main..n - l {
                s += h[b] * h[b + l];
            }
            sums[l] = s;
        }
    }
    let mut v = sums[0];
    for (l, cross) in sums.iter().enumerate().skip(1) {
        let wl = 1.0 - l as f64 / (lags as f64 + 1.0);
        v += 2.0 * wl * cross;
    }
    (sums[0], v.max(0.0))
}

/// The LS ratio over a run of blocks (eq. 10/11 on the LS covariance).
pub fn ls_ratio_over(
    blocks: &[BlockSums],
    model: &LateralModel,
    opts: &RunOptions,
) -> Result<(f64, f64)> {
    let (psi, cov) = fit_ls(&BlockSums::total(blocks), opts)?;
    let r = model.fit_ratio(&psi, &cov)?;
    Ok((r.a, r.var_a))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimate::basis_bank::BasisBank;
    use crate::estimate::blocks::{Pass, ReferenceGram, initial_condition_energy};
    use crate::estimate::iv::{self, IvOptions, clipped_denominator};
    use crate::model::theta_to_psi;
    use crate::sim::{Scenario, simulate};

    /// Blocks of `block_len` samples over a whole flight, with the
    /// reference model fitted on all of it (as the batch IV does).
    fn flight_blocks(s: &Scenario, block_len: usize) -> (Vec<BlockSums>, RunOptions) {
        let f = simulate(s);
        let opts = IvOptions::bias_robust();
        let mut bank = BasisBank::new(&opts.basis_time_constants_s, s.ts).unwrap();
        let mut gram = ReferenceGram::new(bank.len());
        let mut phis = Vec::new();
        let mut phi = vec![0.0; bank.len()];
        for t in 0..s.n {
            bank.step(f.roll.reference[t], &mut phi);
            gram.add(&phi, f.roll.gyro[t], f.roll.accel[t]);
            phis.push(phi.clone());
        }
        let a_r = clipped_denominator(&LateralModel::new(s.ts), None, (-s.ts / 0.5).exp());
        let mut pass = Pass::new(gram.fit().unwrap(), &a_r).unwrap();
        let mut blocks = vec![BlockSums::default()];
        for (t, phi) in phis.iter().enumerate() {
            pass.push(
                f.roll.gyro[t],
                f.roll.accel[t],
                phi,
                blocks.last_mut().unwrap(),
            );
            if (t + 1) % block_len == 0 {
                blocks.push(BlockSums::default());
            }
        }
        blocks.retain(|b| b.rows > 0);
        let ro = RunOptions {
            bias_term: true,
            ic_energy: initial_condition_energy(&a_r),
            hac_lags: 0,
            kappa: None,
        };
        (blocks, ro)
    }

    /// GIVEN a flight WHEN its blocks are summed and solved THEN the
    /// parameters are the batch IV's (same columns, same prefilter, same
    /// instruments), to rounding.
    #[test]
    fn summed_blocks_reproduce_the_batch_iv() {
        let s = Scenario::paper(0.510, 3);
        let f = simulate(&s);
        let batch = iv::estimate(&f.roll.view(), s.ts, &IvOptions::bias_robust()).unwrap();
        let (blocks, ro) = flight_blocks(&s, 200);
        let fit = fit_iv(&BlockSums::total(&blocks), &ro).unwrap();
        let psi_batch = theta_to_psi() * Vector3::from(batch.theta);
        for k in 0..3 {
            let rel = (fit.psi()[k] - psi_batch[k]).abs() / psi_batch[k].abs();
            assert!(rel < 1e-8, "psi{k}: {} vs {}", fit.psi()[k], psi_batch[k]);
        }
        // the ratio differs only by the weighting of eq. 10 (block sandwich
        // against the AR(10) sandwich): far inside one sd
        let r = ratio_over(&blocks, &LateralModel::new(s.ts), &ro).unwrap();
        assert!(
            (r.a - batch.a).abs() < 0.2 * batch.sd(),
            "{} vs {}",
            r.a,
            batch.a
        );
        // and the block sandwich states about the batch's sd
        let ratio = r.sd() / batch.sd();
        assert!(
            (0.7..1.4).contains(&ratio),
            "sd {} vs {}",
            r.sd(),
            batch.sd()
        );
        let info: f64 = r.information.iter().sum();
        assert!(
            (info - 1.0).abs() < 1e-9,
            "information shares sum to {info}"
        );
        let infl: f64 = r.influence.iter().sum();
        assert!(infl.abs() < 1e-9 * r.a, "influences sum to {infl}");
    }

    /// GIVEN a run solved at one noise scale WHEN rescaled to another THEN
    /// it states what a solve at that scale states: the same ratio (to
    /// rounding), model-based variance, weighted covariance and stated
    /// variance.
    #[test]
    fn a_rescaled_run_states_what_a_solve_at_that_scale_does() {
        let s = Scenario::paper(0.455, 5);
        let (blocks, ro) = flight_blocks(&s, 200);
        let model = LateralModel::new(s.ts);
        let at = |k: f64| {
            let o = RunOptions {
                kappa: Some(k),
                ..ro
            };
            ratio_over(&blocks, &model, &o).unwrap()
        };
        // 8: a model-based variance above the block-based ones
        for (from, to) in [(1.0, 8.0), (8.0, 0.5)] {
            let r = at(from).rescaled(from, to);
            let direct = at(to);
            assert!(
                (r.a - direct.a).abs() < 1e-9 * direct.a,
                "{} vs {}",
                r.a,
                direct.a
            );
            let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * y.abs();
            assert!(close(r.var_model.unwrap(), direct.var_model.unwrap()));
            assert!(close(r.var, direct.var), "{} vs {}", r.var, direct.var);
            for (x, y) in r.cov_psi.iter().zip(direct.cov_psi.iter()) {
                assert!(close(*x, *y), "{x} vs {y}");
            }
        }
    }

    /// GIVEN influences of several lengths WHEN their sums of squares and
    /// Bartlett sums are taken in one pass THEN they are bit for bit the
    /// separate sums, for lags that fill their groups of four and lags that do not.
    #[test]
    fn one_pass_hac_sums_are_the_separate_sums() {
        let mut x = 0.37f64;
        for n in [2, 3, 11, 12, 40, 601] {
            let h: Vec<f64> = (0..n)
                .map(|_| {
                    x = (x * 3.9 * (1.0 - x)).clamp(1e-6, 1.0 - 1e-6);
                    (x - 0.5) * 1e-3
                })
                .collect();
            for lags in [0, 1, 4, 10, 16, 17, 30] {
                let (squares, hac) = hac_sums(&h, lags);
                let plain: f64 = h.iter().map(|v| v * v).sum();
                assert_eq!(squares.to_bits(), plain.to_bits(), "n {n} lags {lags}");
                assert_eq!(
                    hac.to_bits(),
                    bartlett(&h, lags).to_bits(),
                    "n {n} lags {lags}"
                );
            }
        }
    }

    #[test]
    fn bartlett_of_alternating_signs_is_smaller_than_of_equal_signs() {
        let alt: Vec<f64> = (0..20)
            .map(|k| if k % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let same = vec![1.0; 20];
        assert!(bartlett(&alt, 2) < 20.0);
        assert!(bartlett(&same, 2) > 20.0);
        assert_eq!(bartlett(&same, 0), 20.0);
    }
}
