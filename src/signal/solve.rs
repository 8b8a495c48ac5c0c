//! Least squares and extended instrumental variables over column slices.
//!
//! Columns are plain slices of equal length (a lagged signal is a shifted
//! sub-slice, never a copy). Columns are equilibrated to unit norm before
//! the normal equations are formed, so regressors of very different size
//! (a filtered level next to a difference) stay well conditioned, and
//! every factorisation failure is an [`EstimateError::Singular`].

use crate::error::{EstimateError, Result};
use nalgebra::{DMatrix, DVector};

/// A dot product written with four accumulators so that it vectorises.
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    acc[0] + acc[1] + acc[2] + acc[3] + tail
}

/// A fitted linear model: coefficients, their covariance and the residual variance.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearFit {
    /// Coefficients, one per regressor column.
    pub coef: DVector<f64>,
    /// Their covariance.
    pub cov: DMatrix<f64>,
    /// Variance of the residual.
    pub residual_var: f64,
    /// Samples used.
    pub n: usize,
}

impl LinearFit {
    /// The fitted values `X coef`.
    pub fn fitted(&self, cols: &[&[f64]]) -> Vec<f64> {
        let n = cols.first().map_or(0, |c| c.len());
        let mut out = vec![0.0; n];
        for (c, k) in cols.iter().zip(self.coef.iter()) {
            for (o, v) in out.iter_mut().zip(c.iter()) {
                *o += k * v;
            }
        }
        out
    }
}

fn check(cols: &[&[f64]], target: &[f64], min_extra: usize) -> Result<usize> {
    let n = target.len();
    if let Some(c) = cols.iter().find(|c| c.len() != n) {
        return Err(EstimateError::LengthMismatch(format!(
            "column of {} samples against target of {n}",
            c.len()
        )));
    }
    if n < cols.len() + min_extra {
        return Err(EstimateError::TooShort {
            needed: cols.len() + min_extra,
            got: n,
        });
    }
    Ok(n)
}

fn norms(cols: &[&[f64]]) -> Result<Vec<f64>> {
    cols.iter()
        .map(|c| {
            let s = dot(c, c).sqrt();
            if s.is_finite() && s > 0.0 {
                Ok(s)
            } else if s.is_finite() {
                Err(EstimateError::Singular("all-zero column"))
            } else {
                Err(EstimateError::NonFinite { what: "regressor" })
            }
        })
        .collect()
}

fn gram(a: &[&[f64]], sa: &[f64], b: &[&[f64]], sb: &[f64]) -> DMatrix<f64> {
    DMatrix::from_fn(a.len(), b.len(), |i, j| dot(a[i], b[j]) / (sa[i] * sb[j]))
}

/// The equilibrated Gram matrix of one set of columns, upper half computed.
pub(crate) fn sym_gram(a: &[&[f64]], s: &[f64]) -> DMatrix<f64> {
    let k = a.len();
    let mut g = DMatrix::zeros(k, k);
    for i in 0..k {
        for j in i..k {
            let v = dot(a[i], a[j]) / (s[i] * s[j]);
            g[(i, j)] = v;
            g[(j, i)] = v;
        }
    }
    g
}

fn residual_var(cols: &[&[f64]], target: &[f64], coef: &DVector<f64>) -> f64 {
    let n = target.len();
    let mut ss = 0.0;
    for t in 0..n {
        let mut e = target[t];
        for (c, k) in cols.iter().zip(coef.iter()) {
            e -= k * c[t];
        }
        ss += e * e;
    }
    ss / (n - cols.len()).max(1) as f64
}

/// Ordinary least squares `target ~ cols`.
pub fn least_squares(cols: &[&[f64]], target: &[f64]) -> Result<LinearFit> {
    least_squares_many(cols, &[target]).map(|mut v| v.remove(0))
}

/// Least squares of several targets on the same columns: one Gram matrix,
/// one factorisation.
pub fn least_squares_many(cols: &[&[f64]], targets: &[&[f64]]) -> Result<Vec<LinearFit>> {
    let mut n = 0;
    for t in targets {
        n = check(cols, t, 1)?;
    }
    let s = norms(cols)?;
    let chol = sym_gram(cols, &s)
        .cholesky()
        .ok_or(EstimateError::Singular("least-squares normal equations"))?;
    let inv = chol.inverse();
    targets
        .iter()
        .map(|target| {
            let r = DVector::from_fn(cols.len(), |i, _| dot(cols[i], target) / s[i]);
            let coef_s = chol.solve(&r);
            let coef = DVector::from_fn(cols.len(), |i, _| coef_s[i] / s[i]);
            let residual_var = residual_var(cols, target, &coef);
            let cov = DMatrix::from_fn(cols.len(), cols.len(), |i, j| {
                residual_var * inv[(i, j)] / (s[i] * s[j])
            });
            finite(LinearFit {
                coef,
                cov,
                residual_var,
                n,
            })
        })
        .collect()
}

/// The moments an IV solve and its covariance share (a covariance that
/// does not assume a white equation error is built from them).
pub(crate) struct IvMoments {
    /// Norms of the instruments (the equilibration).
    pub(crate) sz: Vec<f64>,
    /// Norms of the regressors.
    pub(crate) sx: Vec<f64>,
    /// `Q = (Z'Z)^-1`, equilibrated.
    pub(crate) q: DMatrix<f64>,
    /// `Z'X`, equilibrated.
    pub(crate) rzx: DMatrix<f64>,
    /// `(X'Z Q Z'X)^-1`, equilibrated.
    pub(crate) bread: DMatrix<f64>,
}

/// Extended IV with the moments its covariance came from.
pub(crate) fn iv_solve(
    instruments: &[&[f64]],
    cols: &[&[f64]],
    target: &[f64],
) -> Result<(LinearFit, IvMoments)> {
    let n = check(cols, target, 1)?;
    check(instruments, target, 0)?;
    if instruments.len() < cols.len() {
        return Err(EstimateError::InvalidArgument(format!(
            "{} instruments for {} regressors",
            instruments.len(),
            cols.len()
        )));
    }
    let sz = norms(instruments)?;
    let sx = norms(cols)?;
    let rzx = gram(instruments, &sz, cols, &sx);
    let rzy = DVector::from_fn(instruments.len(), |i, _| {
        dot(instruments[i], target) / sz[i]
    });
    let q = sym_gram(instruments, &sz)
        .cholesky()
        .ok_or(EstimateError::Singular("instrument covariance"))?
        .inverse();
    let chol = (rzx.transpose() * &q * &rzx)
        .cholesky()
        .ok_or(EstimateError::Singular("IV normal equations"))?;
    let coef_s = chol.solve(&(rzx.transpose() * &q * rzy));
    let bread = chol.inverse();
    let coef = DVector::from_fn(cols.len(), |i, _| coef_s[i] / sx[i]);
    let residual_var = residual_var(cols, target, &coef);
    let cov = DMatrix::from_fn(cols.len(), cols.len(), |i, j| {
        residual_var * bread[(i, j)] / (sx[i] * sx[j])
    });
    let fit = finite(LinearFit {
        coef,
        cov,
        residual_var,
        n,
    })?;
    Ok((
        fit,
        IvMoments {
            sz,
            sx,
            q,
            rzx,
            bread,
        },
    ))
}

/// Extended IV: `coef = argmin |Z'(target - X coef)|^2_Q` with `Q = (Z'Z)^-1`,
/// the optimal weighting when the (prefiltered) equation error is white;
/// covariance `lambda (X'Z (Z'Z)^-1 Z'X)^-1` (paper eq. 21 with that Q).
/// Needs at least as many instruments as regressors.
pub fn instrumental_variables(
    instruments: &[&[f64]],
    cols: &[&[f64]],
    target: &[f64],
) -> Result<LinearFit> {
    iv_solve(instruments, cols, target).map(|(fit, _)| fit)
}

pub(crate) fn finite(fit: LinearFit) -> Result<LinearFit> {
    if fit.coef.iter().chain(fit.cov.iter()).all(|v| v.is_finite()) && fit.residual_var.is_finite()
    {
        Ok(fit)
    } else {
        Err(EstimateError::Singular("non-finite solution"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }

    #[test]
    fn dot_matches_naive_sum() {
        let a: Vec<f64> = (0..103).map(|k| k as f64 * 0.5).collect();
        let b: Vec<f64> = (0..103).map(|k| 1.0 - k as f64).collect();
        let naive: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
        assert_relative_eq!(dot(&a, &b), naive, max_relative = 1e-12);
    }

    #[test]
    fn least_squares_recovers_exact_coefficients() {
        let x1: Vec<f64> = (0..200).map(|k| (k as f64 * 0.1).sin()).collect();
        let x2: Vec<f64> = (0..200).map(|k| 1e3 * (k as f64 * 0.037).cos()).collect();
        let y: Vec<f64> = x1
            .iter()
            .zip(&x2)
            .map(|(a, b)| 2.0 * a - 3e-3 * b)
            .collect();
        let fit = least_squares(&[&x1, &x2], &y).unwrap();
        assert_relative_eq!(fit.coef[0], 2.0, epsilon = 1e-9);
        assert_relative_eq!(fit.coef[1], -3e-3, epsilon = 1e-12);
        assert!(fit.residual_var < 1e-20);
    }

    /// GIVEN a regressor correlated with the equation error
    /// WHEN least squares and IV (with an instrument uncorrelated with it) fit it
    /// THEN LS is biased and IV is consistent.
    #[test]
    fn iv_is_consistent_where_least_squares_is_not() {
        let mut seed = 7;
        let n = 20000;
        let mut z = Vec::with_capacity(n);
        let mut x = Vec::with_capacity(n);
        let mut y = Vec::with_capacity(n);
        for _ in 0..n {
            let zi = lcg(&mut seed);
            let e = lcg(&mut seed);
            let xi = zi + 0.8 * e; // x correlated with the error e
            z.push(zi);
            x.push(xi);
            y.push(1.5 * xi + e);
        }
        let ls = least_squares(&[&x], &y).unwrap();
        let iv = instrumental_variables(&[&z], &[&x], &y).unwrap();
        assert!((ls.coef[0] - 1.5).abs() > 0.3, "LS {}", ls.coef[0]);
        assert!(
            (iv.coef[0] - 1.5).abs() < 4.0 * iv.cov[(0, 0)].sqrt(),
            "IV {}",
            iv.coef[0]
        );
    }

    #[test]
    fn singular_and_mismatched_inputs_are_errors() {
        let x = vec![1.0; 10];
        let y = vec![2.0; 10];
        assert!(matches!(
            least_squares(&[&x, &x], &y),
            Err(EstimateError::Singular(_))
        ));
        assert!(matches!(
            least_squares(&[&x[..5]], &y),
            Err(EstimateError::LengthMismatch(_))
        ));
        let zero = vec![0.0; 10];
        assert!(least_squares(&[&zero], &y).is_err());
        assert!(instrumental_variables(&[&x], &[&x, &y], &y).is_err());
    }
}
