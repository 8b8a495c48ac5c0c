//! The ratio estimators: LS (paper eqs. 12-15), EKF (eqs. 16-17) and the
//! closed-loop extended IV (eqs. 18-21) with the project's bias-robust
//! variant, and the fusion of axes.
//!
//! Each is pure: an [`AxisView`](crate::sample::AxisView) and a sample time
//! in, a [`RatioEstimate`] or a typed [`EstimateError`](crate::error::EstimateError) out.

pub mod axis_track;
pub mod basis_bank;
pub mod block_dots;
pub mod blocks;
pub mod change;
pub mod ekf;
pub mod fuse;
pub mod iv;
pub mod ls;
pub mod method_estimates;
pub mod noise_scale;
pub mod pooled_change;
pub mod ratio;
pub mod regression;
pub mod robust_iv;
pub mod segment_solve;
pub mod segments;
pub mod thrust;

pub use ratio::RatioEstimate;

use crate::sample::AxisView;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The estimation methods the project compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Least squares on the ARX form (biased in closed loop).
    Ls,
    /// Extended Kalman filter with `a` as a state, started from the IV estimate.
    Ekf,
    /// The paper's closed-loop extended IV with the structured prefilter.
    Iv,
    /// The IV with the paper's recipe read literally (unstructured AR prefilter).
    IvLiteral,
    /// The project's bias-robust IV: constant term, refined prefilter.
    Ivb,
    /// The bias-robust IV from block sufficient statistics, as the segment
    /// estimator runs it over a flight (refreshes, block variances).
    Ivs,
}

impl Method {
    /// Every method, in table order.
    pub const ALL: [Method; 6] = [
        Method::Ls,
        Method::Ekf,
        Method::Iv,
        Method::IvLiteral,
        Method::Ivb,
        Method::Ivs,
    ];

    /// The name used in JSON and tables.
    pub fn name(self) -> &'static str {
        match self {
            Method::Ls => "ls",
            Method::Ekf => "ekf",
            Method::Iv => "iv",
            Method::IvLiteral => "iv_literal",
            Method::Ivb => "ivb",
            Method::Ivs => "ivs",
        }
    }
}

/// Every method in `methods` on one axis view (failures as None); the EKF
/// runs over the view from the paper IV's estimate, as the paper does.
pub fn estimate_all(
    view: &AxisView<'_>,
    ts: f64,
    methods: &[Method],
) -> BTreeMap<Method, Option<RatioEstimate>> {
    let mut out = BTreeMap::new();
    let iv_paper = methods
        .iter()
        .any(|m| matches!(m, Method::Iv | Method::Ekf))
        .then(|| iv::estimate(view, ts, &iv::IvOptions::paper()).ok())
        .flatten();
    for &m in methods {
        let e = match m {
            Method::Ls => ls::estimate(view, ts).ok(),
            Method::Iv => iv_paper,
            Method::IvLiteral => iv::estimate(view, ts, &iv::IvOptions::literal()).ok(),
            Method::Ivb => iv::estimate(view, ts, &iv::IvOptions::bias_robust()).ok(),
            Method::Ivs => segments::estimate_view(view, ts).ok(),
            Method::Ekf => iv_paper.map(|start| {
                let f = ekf::run(view.gyro, view.accel, ekf::EkfConfig::paper(ts), start.a);
                RatioEstimate {
                    a: f.a(),
                    var_a: f.var_a(),
                    samples: view.len(),
                    ..start
                }
            }),
        };
        out.insert(m, e);
    }
    out
}
