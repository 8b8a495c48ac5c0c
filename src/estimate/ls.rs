//! Least squares on the ARX form (paper eqs. 12-15), then `a` by eq. 10/11.
//!
//! In closed loop the regressors `y(t-1)`, `u(t)` are correlated with the
//! equation error (the measurement noise feeds back through the
//! controller), so LS is biased: it is here as the paper's baseline.

use super::ratio::RatioEstimate;
use super::regression::{Columns, ratio_from_fit};
use crate::error::Result;
use crate::model::LateralModel;
use crate::sample::AxisView;
use crate::signal::solve::least_squares;

/// The LS estimate of `a` from one axis.
pub fn estimate(data: &AxisView<'_>, ts: f64) -> Result<RatioEstimate> {
    data.validate(32)?;
    let cols = Columns::new(data.gyro, data.accel)?;
    let fit = least_squares(&cols.regressors(), &cols.target)?;
    Ok(ratio_from_fit(&LateralModel::new(ts), &fit)?.1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{Scenario, simulate};

    #[test]
    fn least_squares_is_biased_in_closed_loop() {
        let mut errs = Vec::new();
        for seed in 0..4 {
            let s = Scenario::paper(0.455, seed);
            let f = simulate(&s);
            let e = estimate(&f.roll.view(), s.ts).unwrap();
            errs.push(e.a / s.ratio_for(0.455) - 1.0);
        }
        let mean = errs.iter().sum::<f64>() / errs.len() as f64;
        assert!(mean.abs() > 0.05, "LS relative bias {mean}");
    }
}
