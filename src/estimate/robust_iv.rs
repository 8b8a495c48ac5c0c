//! The bias-robust IV's solve: extended IV whose covariance does not
//! assume a white equation error. An estimator, not a solver: it fits an
//! AR model of the residual ([`crate::signal::ar`]), so it lives here,
//! above the solvers it is built from.

use crate::error::Result;
use crate::signal::ar::fit_ar;
use crate::signal::filter::Filter;
use crate::signal::solve::{LinearFit, finite, iv_solve, sym_gram};
use nalgebra::DMatrix;

/// Extended IV as
/// [`instrumental_variables`](crate::signal::solve::instrumental_variables),
/// with the covariance from a sandwich that does not assume a white
/// equation error: the residual is
/// modelled as AR(`ar_order`), `eps = w / D(q)`, so that
/// `sum z(t) eps(t) = sum w(t) z~(t)` with `z~` the instruments filtered
/// backwards in time by `1 / D`, and `Var = sigma_w^2 Z~'Z~`.
pub fn instrumental_variables_robust(
    instruments: &[&[f64]],
    cols: &[&[f64]],
    target: &[f64],
    ar_order: usize,
) -> Result<LinearFit> {
    let (mut fit, m) = iv_solve(instruments, cols, target)?;
    let mut eps = target.to_vec();
    for (c, k) in cols.iter().zip(fit.coef.iter()) {
        for (e, v) in eps.iter_mut().zip(c.iter()) {
            *e -= k * v;
        }
    }
    let (d, sigma2) = fit_ar(&eps, ar_order)?;
    let inv_d = Filter::all_pole(&d);
    let tilde: Vec<Vec<f64>> = instruments
        .iter()
        .zip(&m.sz)
        .map(|(z, s)| {
            let rev: Vec<f64> = z.iter().rev().map(|v| v / s).collect();
            let mut f = inv_d.apply(&rev);
            f.reverse();
            f
        })
        .collect();
    let views: Vec<&[f64]> = tilde.iter().map(|v| v.as_slice()).collect();
    let ones = vec![1.0; views.len()];
    let meat = sym_gram(&views, &ones) * sigma2;
    let half = &m.bread * m.rzx.transpose() * &m.q;
    let cov_s = &half * meat * half.transpose();
    fit.cov = DMatrix::from_fn(cols.len(), cols.len(), |i, j| {
        cov_s[(i, j)] / (m.sx[i] * m.sx[j])
    });
    fit.residual_var = sigma2;
    finite(fit)
}
