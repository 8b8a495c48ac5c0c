//! Signal helpers the estimators are built from: linear filters, least
//! squares and instrumental-variable solvers over column slices, an
//! orthonormal basis for high-order models, AR noise models, and the
//! normal quantile.

pub mod ar;
pub mod decimate;
pub mod filter;
pub mod normal;
pub mod obf;
pub mod solve;
