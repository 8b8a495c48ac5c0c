//! Sufficient statistics of the closed-loop IV, block by block.
//!
//! The IV of [`super::iv`] is a pass over a whole window. Its normal
//! equations, though, are sums over time of products of a dozen filtered
//! columns: the instruments `Z` (the regressors of the noise-free `p0`,
//! `y0`, two extra lags, the constant and the two initial-condition
//! columns), the regressors `X` and the target `y`. This module computes
//! those columns sample by sample, exactly as the batch IV does over a
//! window that starts where the pass starts, and keeps the Gram matrix of
//! the twelve columns per block of samples. The IV, LS and their
//! covariances over any run of blocks are then small solves on summed
//! blocks ([`super::segment_solve`]), never a pass over the data.
//!
//! Column layout (indices into [`BlockSums`]):
//!
//! ```text
//! Z: 0 y0(t-1)  1 y0(t-1)-y0(t-2)  2 u0(t)  3 y0(t-1)-2y0(t-2)+y0(t-3)  4 u0(t)-u0(t-1)
//!    5 constant  6 initial condition 0  7 initial condition 1
//! X: 8 y(t-1)   9 y(t-1)-y(t-2)   10 u(t)   and 5, 6, 7 (their own instruments)
//! y: 11 y(t)
//! ```
//!
//! all filtered by `L = 1 / A_r` (the structured prefilter with `D = 1`,
//! roots clipped, [`super::iv::clipped_denominator`]) from zero state at the
//! pass start, the first `T0 + 4` samples dropped, as the batch IV.
//!
//! What depends on the data is frozen per pass: the reference model that
//! makes `p0`, `y0` ([`InstrumentModel`], fitted from [`ReferenceGram`];
//! a refit starts a new pass over the segment, [`super::axis_track`]) and
//! the prefilter (fixed per segment; with the clip at a 0.5 s time
//! constant it depends on `a` only for `a > 2 /s`).

use crate::error::{EstimateError, Result};
use nalgebra::{DMatrix, DVector};

/// Number of filtered columns.
pub const COLS: usize = 12;
/// Packed upper-triangular size of their Gram matrix.
pub const PACKED: usize = COLS * (COLS + 1) / 2;
/// Instrument columns of the bias-robust IV.
pub const Z_IDX: [usize; 8] = [0, 1, 2, 3, 4, 5, 6, 7];
/// Regressor columns of the bias-robust IV (psi first, then constant, ICs).
pub const X_IDX: [usize; 6] = [8, 9, 10, 5, 6, 7];
/// The target column.
pub const Y_IDX: usize = 11;
/// The constant column.
pub const CONST_IDX: usize = 5;
/// The two initial-condition columns.
pub const IC_IDX: [usize; 2] = [6, 7];
/// Rows skipped after the first column row: the filter's start.
const DROP: usize = 4;
/// First sample index the columns start at (three lags).
const T0: usize = 3;

/// Columns made with the instrument model (`y0`, `u0` and their lags: Z
/// columns 0 to 4); the others are the same in every pass that starts at
/// the same sample with the same prefilter.
pub const MODEL_COLS: usize = 5;
/// Packed entries with a row among [`MODEL_COLS`]: they come first.
pub const MODEL_ENTRIES: usize = packed(MODEL_COLS, MODEL_COLS);

/// Packed index of `(i, j)`, `i <= j`.
pub const fn packed(i: usize, j: usize) -> usize {
    i * COLS - i * (i + 1) / 2 + j
}

/// The Gram matrix of the twelve filtered columns over one block (or a
/// sum of blocks), and the rows in it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockSums {
    gram: [f64; PACKED],
    /// Rows accumulated.
    pub rows: u32,
}

impl Default for BlockSums {
    fn default() -> Self {
        Self {
            gram: [0.0; PACKED],
            rows: 0,
        }
    }
}

impl BlockSums {
    /// The packed Gram matrix (index with [`packed`]).
    #[inline]
    pub fn packed(&self) -> &[f64; PACKED] {
        &self.gram
    }

    /// `sum_t c_i(t) c_j(t)`.
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        self.gram[packed(i, j)]
    }

    /// Adds one row of columns.
    #[inline]
    pub fn add_row(&mut self, c: &[f64; COLS]) {
        self.add_row_rows(c, COLS);
    }

    /// Adds one row of columns to the entries of the instrument model's
    /// columns only (the first [`MODEL_ENTRIES`]; [`Pass::push_model_part`]).
    #[inline]
    pub fn add_row_model_part(&mut self, c: &[f64; COLS]) {
        self.add_row_rows(c, MODEL_COLS);
    }

    /// Copies the entries that do not depend on the instrument model (all
    /// but the first [`MODEL_ENTRIES`]) from `other`.
    pub fn copy_model_free(&mut self, other: &BlockSums) {
        self.gram[MODEL_ENTRIES..].copy_from_slice(&other.gram[MODEL_ENTRIES..]);
    }

    /// Adds `c_i c_j` for the packed rows `i < rows` (the entries in the
    /// same order as the whole triangle; each entry its own sum), each row
    /// of the triangle with its length known at compile time
    /// ([`tri_row`]: vector code without bounds checks; the loop over rows
    /// of varying length was a twentieth of a replay).
    #[inline(always)]
    fn add_row_rows(&mut self, c: &[f64; COLS], rows: usize) {
        let g = &mut self.gram;
        let mut at = 0;
        macro_rules! rows {
            ($($n:literal)*) => {$(
                if COLS - $n < rows {
                    tri_row::<$n, COLS>(&mut g[at..at + $n], c);
                    at += $n;
                }
            )*};
        }
        // the row lengths above are those of twelve columns
        const _: () = assert!(COLS == 12);
        rows!(12 11 10 9 8 7 6 5 4 3 2 1);
        debug_assert!(at <= PACKED);
        self.rows += 1;
    }

    /// Adds another block's sums.
    pub fn add(&mut self, other: &BlockSums) {
        for (a, b) in self.gram.iter_mut().zip(&other.gram) {
            *a += b;
        }
        self.rows += other.rows;
    }

    /// Takes another block's sums away again.
    pub fn subtract(&mut self, other: &BlockSums) {
        for (a, b) in self.gram.iter_mut().zip(&other.gram) {
            *a -= b;
        }
        self.rows -= other.rows;
    }

    /// The sum of a run of blocks.
    pub fn total<'a>(blocks: impl IntoIterator<Item = &'a BlockSums>) -> BlockSums {
        let mut s = BlockSums::default();
        for b in blocks {
            s.add(b);
        }
        s
    }

    /// The sub-matrix `sum_t c_rows(t) c_cols(t)'`.
    pub fn matrix(&self, rows: &[usize], cols: &[usize]) -> DMatrix<f64> {
        DMatrix::from_fn(rows.len(), cols.len(), |i, j| self.get(rows[i], cols[j]))
    }

    /// The vector `sum_t c_rows(t) c_col(t)`.
    pub fn vector(&self, rows: &[usize], col: usize) -> DVector<f64> {
        DVector::from_fn(rows.len(), |i, _| self.get(rows[i], col))
    }
}

/// Row `i = K - N` of a packed triangle of `K` columns: `g[j - i] += c_i
/// c_j` for `j = i..K`.
#[inline(always)]
fn tri_row<const N: usize, const K: usize>(g: &mut [f64], c: &[f64; K]) {
    let g: &mut [f64; N] = g.try_into().expect("a row of the triangle");
    let ci = c[K - N];
    let cj: &[f64; N] = c[K - N..].try_into().expect("a row of the triangle");
    for j in 0..N {
        g[j] += ci * cj[j];
    }
}

/// Coefficients of the reference models `delta -> gyro` and `delta ->
/// accel` on the basis signals plus a constant (the last coefficient).
#[derive(Debug, Clone, PartialEq)]
pub struct InstrumentModel {
    /// Gyro model.
    pub gyro: Vec<f64>,
    /// Accelerometer model.
    pub accel: Vec<f64>,
}

/// [`InstrumentModel`] laid out for the per-sample products: the gyro and
/// accelerometer coefficients of each basis signal side by side, so that
/// both models' sums advance in one vector operation a signal (each sum
/// still adds its products in the order of the basis, as before).
#[derive(Debug, Clone, PartialEq)]
struct PairedModel {
    /// `[gyro, accel]` coefficient of each basis signal.
    coefs: Vec<[f64; 2]>,
    /// `[gyro, accel]` constants.
    constant: [f64; 2],
}

impl PairedModel {
    fn new(m: &InstrumentModel) -> Self {
        let k = m.gyro.len().min(m.accel.len()).saturating_sub(1);
        Self {
            coefs: (0..k).map(|i| [m.gyro[i], m.accel[i]]).collect(),
            constant: [
                m.gyro.get(k).copied().unwrap_or(0.0),
                m.accel.get(k).copied().unwrap_or(0.0),
            ],
        }
    }

    /// `(p0, y0)`: the constant plus the products with `phi`, in order
    /// (the default basis with its length known at compile time: the loop
    /// unrolled, without a zip's tests).
    #[inline]
    fn outputs(&self, phi: &[f64]) -> (f64, f64) {
        match (
            <&[[f64; 2]; DEFAULT_K - 1]>::try_from(self.coefs.as_slice()),
            phi.get(..DEFAULT_K - 1)
                .map(<&[f64; DEFAULT_K - 1]>::try_from),
        ) {
            (Ok(c), Some(Ok(f))) => Self::sum(self.constant, c, f),
            _ => Self::sum(self.constant, &self.coefs, phi),
        }
    }

    #[inline(always)]
    fn sum(mut s: [f64; 2], coefs: &[[f64; 2]], phi: &[f64]) -> (f64, f64) {
        for (c, f) in coefs.iter().zip(phi) {
            s[0] += c[0] * f;
            s[1] += c[1] * f;
        }
        (s[0], s[1])
    }
}

/// Basis signals and the constant of the default basis
/// ([`super::iv::default_basis`]): its sums take a path with every length
/// fixed ([`ReferenceGram::add`]).
const DEFAULT_K: usize = 17;

/// The least-squares sums of the reference models: the Gram matrix of the
/// basis signals and a constant, and their products with gyro and accel.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceGram {
    k: usize,
    /// Packed upper triangle of `[phi, 1] [phi, 1]'`.
    gram: Vec<f64>,
    with_gyro: Vec<f64>,
    with_accel: Vec<f64>,
    /// `[phi, 1]` of the sample being added.
    scratch: Vec<f64>,
    /// Samples accumulated.
    pub samples: usize,
}

impl ReferenceGram {
    /// Empty sums for `basis` basis signals.
    pub fn new(basis: usize) -> Self {
        let k = basis + 1;
        Self {
            k,
            gram: vec![0.0; k * (k + 1) / 2],
            with_gyro: vec![0.0; k],
            with_accel: vec![0.0; k],
            scratch: vec![1.0; k],
            samples: 0,
        }
    }

    /// Adds one sample (`phi` without the constant).
    #[inline]
    pub fn add(&mut self, phi: &[f64], gyro: f64, accel: f64) {
        if self.k == DEFAULT_K {
            self.add_default(phi, gyro, accel);
        } else {
            self.add_any(phi, gyro, accel);
        }
    }

    /// [`Self::add`] for the default basis, every length known at compile
    /// time (the same products and additions per entry as
    /// [`Self::add_any`]; the loops over rows of varying length were a
    /// tenth of a replay).
    fn add_default(&mut self, phi: &[f64], gyro: f64, accel: f64) {
        const K: usize = DEFAULT_K;
        let mut v = [1.0f64; K];
        v[..K - 1].copy_from_slice(&phi[..K - 1]);
        let wg: &mut [f64; K] = self.with_gyro.as_mut_slice().try_into().expect("K sums");
        for (w, vi) in wg.iter_mut().zip(&v) {
            *w += vi * gyro;
        }
        let wa: &mut [f64; K] = self.with_accel.as_mut_slice().try_into().expect("K sums");
        for (w, vi) in wa.iter_mut().zip(&v) {
            *w += vi * accel;
        }
        let g = &mut self.gram;
        let mut at = 0;
        macro_rules! rows {
            ($($n:literal)*) => {$(
                tri_row::<$n, K>(&mut g[at..at + $n], &v);
                at += $n;
            )*};
        }
        rows!(17 16 15 14 13 12 11 10 9 8 7 6 5 4 3 2 1);
        debug_assert_eq!(at, g.len());
        self.samples += 1;
    }

    fn add_any(&mut self, phi: &[f64], gyro: f64, accel: f64) {
        let k = self.k;
        let v = &mut self.scratch;
        v[..k - 1].copy_from_slice(&phi[..k - 1]);
        let mut rest = &mut self.gram[..];
        for i in 0..k {
            let vi = v[i];
            self.with_gyro[i] += vi * gyro;
            self.with_accel[i] += vi * accel;
            let (row, tail) = rest.split_at_mut(k - i);
            for (g, vj) in row.iter_mut().zip(&v[i..]) {
                *g += vi * vj;
            }
            rest = tail;
        }
        self.samples += 1;
    }

    /// The least-squares models (equilibrated Cholesky, as
    /// [`crate::signal::solve::least_squares_many`]).
    pub fn fit(&self) -> Result<InstrumentModel> {
        let k = self.k;
        let mut g = DMatrix::zeros(k, k);
        let mut idx = 0;
        for i in 0..k {
            for j in i..k {
                g[(i, j)] = self.gram[idx];
                g[(j, i)] = self.gram[idx];
                idx += 1;
            }
        }
        let s: Vec<f64> = (0..k).map(|i| g[(i, i)].sqrt()).collect();
        if s.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(EstimateError::NoExcitation(
                "the reference does not move".into(),
            ));
        }
        let ge = DMatrix::from_fn(k, k, |i, j| g[(i, j)] / (s[i] * s[j]));
        let chol = ge.cholesky().ok_or(EstimateError::NoExcitation(
            "the reference does not move".into(),
        ))?;
        let solve = |rhs: &[f64]| -> Vec<f64> {
            let r = DVector::from_fn(k, |i, _| rhs[i] / s[i]);
            let c = chol.solve(&r);
            (0..k).map(|i| c[i] / s[i]).collect()
        };
        let m = InstrumentModel {
            gyro: solve(&self.with_gyro),
            accel: solve(&self.with_accel),
        };
        if m.gyro.iter().chain(&m.accel).all(|v| v.is_finite()) {
            Ok(m)
        } else {
            Err(EstimateError::Singular("reference model"))
        }
    }
}

/// The twelve columns' second-order all-pole filters `y = x - a1 y1 - a2
/// y2`, one array per lag (structure of arrays): a step is the same
/// operations per column as a loop over the filters, in vector code (the
/// filters one by one, each with its two states side by side, were a
/// tenth of a replay).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct ColumnFilters {
    /// `y(t-1)` of each column.
    y1: [f64; COLS],
    /// `y(t-2)` of each column.
    y2: [f64; COLS],
}

impl ColumnFilters {
    /// Filters one row of raw columns into `out` and advances the states.
    #[inline(always)]
    fn step(&mut self, a1: f64, a2: f64, raw: &[f64; COLS]) -> [f64; COLS] {
        let mut out = [0.0; COLS];
        for i in 0..COLS {
            out[i] = raw[i] - a1 * self.y1[i] - a2 * self.y2[i];
        }
        self.y2 = self.y1;
        self.y1 = out;
        out
    }
}

/// The sample-by-sample column builder of one pass: from its first sample
/// it computes the twelve filtered columns exactly as the batch IV over a
/// window starting there, and adds each row to the block the caller gives.
#[derive(Debug, Clone, PartialEq)]
pub struct Pass {
    model: PairedModel,
    /// `A_r = 1 + a1 q^-1 + a2 q^-2`.
    a1: f64,
    a2: f64,
    /// Samples seen since the pass start.
    k: usize,
    /// Lags: measured y, gyro, u; noise-free y0, p0, u0 (index 0 = t-1).
    y: [f64; 3],
    g: [f64; 2],
    u1: f64,
    y0: [f64; 3],
    p0: [f64; 2],
    u01: f64,
    filters: ColumnFilters,
}

impl Pass {
    /// A pass with the reference model `model` and the prefilter
    /// denominator `a_r` (`[1, a1, a2]`).
    pub fn new(model: InstrumentModel, a_r: &[f64]) -> Result<Self> {
        if a_r.len() != 3 || a_r[0] != 1.0 || !a_r.iter().all(|v| v.is_finite()) {
            return Err(EstimateError::InvalidArgument(format!(
                "prefilter denominator {a_r:?}"
            )));
        }
        Ok(Self {
            model: PairedModel::new(&model),
            a1: a_r[1],
            a2: a_r[2],
            k: 0,
            y: [0.0; 3],
            g: [0.0; 2],
            u1: 0.0,
            y0: [0.0; 3],
            p0: [0.0; 2],
            u01: 0.0,
            filters: ColumnFilters::default(),
        })
    }

    /// One sample: gyro, accel (paper sign) and the basis signals of the
    /// reference at this sample; the row, once past the filter start, goes
    /// into `block`.
    #[inline]
    pub fn push(&mut self, gyro: f64, accel: f64, phi: &[f64], block: &mut BlockSums) {
        self.push_rows::<true>(gyro, accel, phi, block);
    }

    /// [`Self::push`] adding only the entries of the instrument model's
    /// columns to `block` ([`BlockSums::add_row_model_part`]): a refit's
    /// pass over samples whose other entries an earlier pass with the same
    /// start and prefilter summed already ([`BlockSums::copy_model_free`]).
    #[inline]
    pub fn push_model_part(&mut self, gyro: f64, accel: f64, phi: &[f64], block: &mut BlockSums) {
        self.push_rows::<false>(gyro, accel, phi, block);
    }

    #[inline(always)]
    fn push_rows<const ALL: bool>(
        &mut self,
        gyro: f64,
        accel: f64,
        phi: &[f64],
        block: &mut BlockSums,
    ) {
        let (p0, y0) = self.model.outputs(phi);
        let k = self.k;
        let u = if k >= 2 {
            gyro + 2.0 * self.g[0] + self.g[1]
        } else {
            0.0
        };
        let u0 = if k >= 2 {
            p0 + 2.0 * self.p0[0] + self.p0[1]
        } else {
            0.0
        };
        if k >= T0 {
            let r = k - T0;
            let (y, z) = (&self.y, &self.y0);
            let raw = [
                z[0],
                z[0] - z[1],
                u0,
                z[0] - 2.0 * z[1] + z[2],
                u0 - self.u01,
                1.0,
                if r == 0 { 1.0 } else { 0.0 },
                if r == 1 { 1.0 } else { 0.0 },
                y[0],
                y[0] - y[1],
                u,
                accel,
            ];
            let row = self.filters.step(self.a1, self.a2, &raw);
            if r >= DROP {
                if ALL {
                    block.add_row(&row);
                } else {
                    block.add_row_model_part(&row);
                }
            }
        }
        self.y = [accel, self.y[0], self.y[1]];
        self.g = [gyro, self.g[0]];
        self.u1 = u;
        self.y0 = [y0, self.y0[0], self.y0[1]];
        self.p0 = [p0, self.p0[0]];
        self.u01 = u0;
        self.k += 1;
    }
}

/// Energy of an initial-condition column over its whole life: a column
/// whose sum of squares in a run is below `1e-8` of it carries nothing
/// there and is left out of that run's solve.
pub fn initial_condition_energy(a_r: &[f64]) -> f64 {
    let (a1, a2) = (a_r[1], a_r[2]);
    let (mut y1, mut y2, mut e) = (0.0f64, 0.0f64, 0.0f64);
    for r in 0..1_000_000 {
        let x = if r == 0 { 1.0 } else { 0.0 };
        let v = x - a1 * y1 - a2 * y2;
        y2 = y1;
        y1 = v;
        if r >= DROP {
            e += v * v;
        }
        // past the peak, once the tail adds nothing
        if r > 16 && v * v < 1e-18 * e && y2 * y2 < 1e-18 * e {
            break;
        }
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    /// GIVEN the default basis and another WHEN samples are added THEN
    /// the fixed-length path sums what the general one does, bit for bit.
    #[test]
    fn reference_sums_of_the_default_basis_are_the_general_ones() {
        let mut fixed = ReferenceGram::new(DEFAULT_K - 1);
        let mut any = ReferenceGram::new(DEFAULT_K - 1);
        for t in 0..50 {
            let phi: Vec<f64> = (0..DEFAULT_K - 1)
                .map(|i| ((t * 13 + i * 7) % 19) as f64 / 5.0 - 1.7)
                .collect();
            let (g, a) = (t as f64 * 0.1 - 2.0, 1.5 - t as f64 * 0.03);
            fixed.add(&phi, g, a);
            any.add_any(&phi, g, a);
        }
        assert_eq!(fixed.samples, 50);
        let bits = |r: &ReferenceGram| -> Vec<u64> {
            r.gram
                .iter()
                .chain(&r.with_gyro)
                .chain(&r.with_accel)
                .map(|v| v.to_bits())
                .collect()
        };
        assert_eq!(bits(&fixed), bits(&any));
        assert_eq!(DEFAULT_K, crate::estimate::iv::default_basis().len() + 1);
    }

    /// GIVEN rows added whole to one block and split (the model's part
    /// added, the rest copied from the whole) to another THEN the two are
    /// the same bit for bit, and the model's entries are the first ones.
    #[test]
    fn model_part_and_copied_rest_make_the_whole_block() {
        let (mut whole, mut part) = (BlockSums::default(), BlockSums::default());
        for t in 0..40 {
            let row: [f64; COLS] =
                std::array::from_fn(|i| ((t * 7 + i * 5) % 13) as f64 / 3.0 - 1.9);
            whole.add_row(&row);
            part.add_row_model_part(&row);
        }
        assert_ne!(part, whole);
        part.copy_model_free(&whole);
        assert_eq!(part, whole);
        assert_eq!(MODEL_ENTRIES, packed(MODEL_COLS - 1, COLS - 1) + 1);
        assert!(Z_IDX[..MODEL_COLS].iter().all(|&i| i < MODEL_COLS));
        assert_eq!(CONST_IDX, MODEL_COLS);
    }

    #[test]
    fn packed_index_is_dense_and_symmetric() {
        let mut seen = [false; PACKED];
        for i in 0..COLS {
            for j in i..COLS {
                assert!(!seen[packed(i, j)]);
                seen[packed(i, j)] = true;
            }
        }
        assert!(seen.iter().all(|s| *s));
        let mut b = BlockSums::default();
        let row: [f64; COLS] = std::array::from_fn(|i| i as f64 + 1.0);
        b.add_row(&row);
        assert_eq!(b.get(3, 7), 4.0 * 8.0);
        assert_eq!(b.get(7, 3), 4.0 * 8.0);
    }
}
