//! Every method's ratio per axis over one segment: the shape of a replay
//! summary's `estimates` (interface.md), which lists the reference methods
//! beside the published one so that a reader can compare them on the same
//! data.

use super::Method;
use super::ekf::Ekf;
use super::fuse::Gaussian;
use super::segments::OtherMethods;
use std::collections::BTreeMap;

/// Per method, the ratio and its variance per axis (roll, then pitch), 1/s.
pub type MethodEstimates = BTreeMap<Method, Vec<Option<Gaussian>>>;

/// Every method over a segment: the segment IV `ivb` as the pipeline
/// publishes it (None: no current segment), the paper IV (no constant)
/// and LS on the same blocks (`others`, one per axis), and the EKF as the
/// pipeline runs it (only while there is a segment: between flights its
/// state describes no flight).
pub fn method_estimates(
    ivb: Option<&[Option<Gaussian>]>,
    others: Vec<OtherMethods>,
    ekfs: &[Ekf],
) -> MethodEstimates {
    let mut out = MethodEstimates::new();
    for (i, (other, ekf)) in others.into_iter().zip(ekfs).enumerate() {
        out.entry(Method::Ivb)
            .or_default()
            .push(ivb.and_then(|r| r.get(i).copied().flatten()));
        out.entry(Method::Iv)
            .or_default()
            .push(other.paper.map(|p| Gaussian::new(p.a, p.var)));
        out.entry(Method::Ls).or_default().push(other.ls);
        out.entry(Method::Ekf)
            .or_default()
            .push(ivb.is_some().then(|| Gaussian::new(ekf.a(), ekf.var_a())));
    }
    out
}
