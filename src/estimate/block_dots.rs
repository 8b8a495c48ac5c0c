//! The two dot products of every block's packed Gram matrix with the
//! coefficient vectors of a run solve: the blocks' influences and
//! information shares ([`super::segment_solve`]).
//!
//! For blocks `p_b` (78 packed entries) and coefficient vectors `alpha`,
//! `beta`, the results are
//!
//! ```text
//! h_b = sum_k alpha_k p_b,k,      i_b = sum_k beta_k p_b,k
//! ```
//!
//! each summed exactly as [`crate::signal::solve::dot`] sums it: four
//! lanes, lane `l` adding the products of entries `k = l mod 4` (`k < 76`)
//! in increasing `k`, then `lane0 + lane1 + lane2 + lane3 + tail`, the tail
//! being entries 76 and 77.
//!
//! Most coefficients are exact zeros: `alpha` is non-zero only in the rows
//! of the instruments and the columns of the regressors and the target,
//! `beta` only there and in the three columns of psi (26 and 12 of the 78
//! entries when the initial-condition columns are out of the solve). A
//! product with an exact zero adds an exact zero, which changes no lane:
//! a lane starts at `+0` and can never become `-0` (`x + y` is `-0` only
//! for two `-0`), and `x + (+-0) = x` for every other `x`. So the groups of
//! four entries whose coefficients are all zero are left out, with results
//! bit for bit the full products'. That holds while the blocks are finite
//! (`0 * inf` is NaN): the blocks' sum tells, since a non-finite entry of a
//! block stays non-finite in every sum that includes it; with a
//! non-finite sum every product is taken.
//!
//! Which groups are left out is fixed at compile time for the two
//! patterns a segment has (the initial-condition columns in the solve or
//! out of it), so that each variant is a straight run of vector products
//! (a run-time list of groups cost more than the products it saved); any
//! other pattern takes every group. The variant chosen only drops
//! products with exact zeros: a pattern that does not fit falls to a
//! larger one.
//!
//! On the 600-block segment cap this was most of a second's work: two
//! products of 78 per block, 303 k instructions a second per axis, the
//! compiler pairing two blocks in one vector register (shuffles for every
//! load). One block at a time, four lanes in two vector registers per
//! product, and only the groups that carry coefficients: see
//! docs/results.md for the counts and times.

use super::blocks::{BlockSums, IC_IDX, PACKED, X_IDX, Y_IDX, Z_IDX, packed};

/// Entries in whole groups of four.
const FULL: usize = PACKED / 4 * 4;
/// Groups of four.
const GROUPS: usize = FULL / 4;
/// The bit of a group mask for the two entries past the groups.
const TAIL_BIT: u32 = 1 << GROUPS;
/// Every group and the tail.
const ALL: u32 = (TAIL_BIT << 1) - 1;

/// The groups (and the tail) holding any entry `(r, c)` with `r` in
/// `rows` and `c` in `cols`, neither in `skip`.
const fn groups_of(rows: &[usize], cols: &[usize], skip: &[usize]) -> u32 {
    let mut m = 0u32;
    let mut a = 0;
    while a < rows.len() {
        let mut b = 0;
        while b < cols.len() {
            let (r, c) = (rows[a], cols[b]);
            if !contains(skip, r) && !contains(skip, c) {
                let k = if r <= c { packed(r, c) } else { packed(c, r) };
                m |= if k < FULL { 1 << (k / 4) } else { TAIL_BIT };
            }
            b += 1;
        }
        a += 1;
    }
    m
}

const fn contains(set: &[usize], x: usize) -> bool {
    let mut i = 0;
    while i < set.len() {
        if set[i] == x {
            return true;
        }
        i += 1;
    }
    false
}

/// The columns of psi: the first three regressors.
const PSI: &[usize] = X_IDX.split_at(3).0;

/// `alpha`'s groups: instruments times regressors and target.
const fn influence_groups(skip: &[usize]) -> u32 {
    groups_of(&Z_IDX, &X_IDX, skip) | groups_of(&Z_IDX, &[Y_IDX], skip)
}

/// `beta`'s groups: instruments times psi's regressors.
const fn information_groups(skip: &[usize]) -> u32 {
    groups_of(&Z_IDX, PSI, skip)
}

/// The group indices of a mask (without the tail), `N` its count.
const fn list<const N: usize>(mask: u32) -> [usize; N] {
    let mut out = [0usize; N];
    let (mut g, mut n) = (0, 0);
    while g < GROUPS {
        if mask & (1 << g) != 0 {
            out[n] = g;
            n += 1;
        }
        g += 1;
    }
    out
}

/// With the initial-condition columns in the solve (near a pass start).
const H_IC: u32 = influence_groups(&[]);
const I_IC: u32 = information_groups(&[]);
/// Without them.
const H_NO_IC: u32 = influence_groups(&IC_IDX);
const I_NO_IC: u32 = information_groups(&IC_IDX);

const H_IC_LIST: [usize; H_IC.count_ones() as usize] = list(H_IC);
const I_IC_LIST: [usize; I_IC.count_ones() as usize] = list(I_IC);
const H_NO_IC_LIST: [usize; H_NO_IC.count_ones() as usize] = list(H_NO_IC);
const I_NO_IC_LIST: [usize; I_NO_IC.count_ones() as usize] = list(I_NO_IC);
const ALL_LIST: [usize; GROUPS] = list(ALL);

// the pattern without the initial conditions lies inside the one with
// them, and neither needs the tail
const _: () = assert!(
    H_NO_IC & !H_IC == 0
        && I_NO_IC & !I_IC == 0
        && H_NO_IC_LIST.len() < H_IC_LIST.len()
        && H_IC & TAIL_BIT == 0
);

/// The groups (and tail) where `w` has a non-zero coefficient.
fn mask_of(w: &[f64; PACKED]) -> u32 {
    let mut m = 0;
    for (k, v) in w.iter().enumerate() {
        if *v != 0.0 {
            m |= if k < FULL { 1 << (k / 4) } else { TAIL_BIT };
        }
    }
    m
}

/// `(alpha . p_b, beta . p_b)` for every block's packed Gram matrix `p_b`,
/// each bit for bit what [`crate::signal::solve::dot`] gives. `sum` is the
/// blocks' sum, or a running sum that includes them (module docs: only a
/// finite one lets exact-zero products be left out).
pub fn block_dots(
    alpha: &[f64; PACKED],
    beta: &[f64; PACKED],
    blocks: &[BlockSums],
    sum: &BlockSums,
) -> (Vec<f64>, Vec<f64>) {
    let finite = sum.packed().iter().all(|v| v.is_finite());
    let (mh, mi) = (mask_of(alpha), mask_of(beta));
    let fits = |h: u32, i: u32| finite && mh & !h == 0 && mi & !i == 0;
    if fits(H_NO_IC, I_NO_IC) {
        dots(alpha, beta, blocks, (&H_NO_IC_LIST, &I_NO_IC_LIST), false)
    } else if fits(H_IC, I_IC) {
        dots(alpha, beta, blocks, (&H_IC_LIST, &I_IC_LIST), false)
    } else {
        dots(alpha, beta, blocks, (&ALL_LIST, &ALL_LIST), true)
    }
}

/// The products over the groups listed (and the tail, when `tail`).
#[inline(always)]
fn dots<const NH: usize, const NI: usize>(
    alpha: &[f64; PACKED],
    beta: &[f64; PACKED],
    blocks: &[BlockSums],
    (hg, ig): (&[usize; NH], &[usize; NI]),
    tail: bool,
) -> (Vec<f64>, Vec<f64>) {
    let mut h = vec![0.0; blocks.len()];
    let mut i = vec![0.0; blocks.len()];
    for ((b, hb), ib) in blocks.iter().zip(&mut h).zip(&mut i) {
        let p = b.packed();
        *hb = lanes(alpha, p, hg);
        *ib = lanes(beta, p, ig);
        if tail {
            *hb += tail_dot(alpha, p);
            *ib += tail_dot(beta, p);
        }
    }
    (h, i)
}

/// `lane0 + lane1 + lane2 + lane3` over the groups listed.
#[inline(always)]
fn lanes<const N: usize>(w: &[f64; PACKED], p: &[f64; PACKED], groups: &[usize; N]) -> f64 {
    let mut a = [0.0f64; 4];
    for g in groups {
        let w4: &[f64; 4] = w[4 * g..4 * g + 4].try_into().expect("a group of four");
        let p4: &[f64; 4] = p[4 * g..4 * g + 4].try_into().expect("a group of four");
        for k in 0..4 {
            a[k] += w4[k] * p4[k];
        }
    }
    a[0] + a[1] + a[2] + a[3]
}

/// The products of the two entries past the groups, summed as `dot` does.
#[inline(always)]
fn tail_dot(w: &[f64; PACKED], p: &[f64; PACKED]) -> f64 {
    w[FULL..].iter().zip(&p[FULL..]).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimate::blocks::COLS;
    use crate::signal::solve::dot;

    /// A deterministic sequence of awkward values.
    struct Values(f64);

    impl Values {
        fn next(&mut self) -> f64 {
            self.0 = (self.0 * 3.9 * (1.0 - self.0)).clamp(1e-6, 1.0 - 1e-6);
            (self.0 - 0.5) * 1e3
        }
    }

    fn blocks(n: usize, v: &mut Values) -> Vec<BlockSums> {
        (0..n)
            .map(|_| {
                let mut b = BlockSums::default();
                let row: [f64; COLS] = std::array::from_fn(|_| v.next());
                b.add_row(&row);
                let row: [f64; COLS] = std::array::from_fn(|_| v.next() * 1e-3);
                b.add_row(&row);
                b
            })
            .collect()
    }

    /// Coefficients with the zeros of a solve over instruments `z`,
    /// regressors `x` (psi first) and the target.
    fn coefficients(z: &[usize], x: &[usize], v: &mut Values) -> ([f64; PACKED], [f64; PACKED]) {
        let (mut alpha, mut beta) = ([0.0; PACKED], [0.0; PACKED]);
        let at = |r: usize, c: usize| if r <= c { packed(r, c) } else { packed(c, r) };
        for r in z {
            alpha[at(*r, Y_IDX)] += v.next();
            for (k, c) in x.iter().enumerate() {
                alpha[at(*r, *c)] -= v.next();
                if k < 3 {
                    beta[at(*r, *c)] += v.next() * 1e-4;
                }
            }
        }
        (alpha, beta)
    }

    fn without_ic(cols: &[usize]) -> Vec<usize> {
        cols.iter()
            .copied()
            .filter(|c| !IC_IDX.contains(c))
            .collect()
    }

    fn assert_plain(alpha: &[f64; PACKED], beta: &[f64; PACKED], blocks: &[BlockSums]) {
        let (h, i) = block_dots(alpha, beta, blocks, &BlockSums::total(blocks));
        assert_eq!(h.len(), blocks.len());
        for (k, b) in blocks.iter().enumerate() {
            assert_eq!(h[k].to_bits(), dot(alpha, b.packed()).to_bits(), "h {k}");
            assert_eq!(i[k].to_bits(), dot(beta, b.packed()).to_bits(), "i {k}");
        }
    }

    /// GIVEN the zero patterns of the solves a segment makes (with and
    /// without the initial-condition columns, with and without the
    /// constant) and a dense one WHEN the products are taken THEN each is
    /// bit for bit the plain dot product over all 78 entries.
    #[test]
    fn products_are_the_plain_dot_products_for_every_pattern() {
        let mut v = Values(0.3);
        let no_ic = without_ic(&Z_IDX);
        let no_ic_x = without_ic(&X_IDX);
        let paper_z: Vec<usize> = no_ic.iter().copied().filter(|c| *c != 5).collect();
        let patterns: [(&[usize], &[usize]); 4] = [
            (&Z_IDX, &X_IDX),
            (&no_ic, &no_ic_x),
            (&paper_z, &X_IDX[..3]),
            (&Z_IDX[..7], &X_IDX[..5]),
        ];
        for (z, x) in patterns {
            let (alpha, beta) = coefficients(z, x, &mut v);
            for n in [0, 1, 2, 5, 8] {
                assert_plain(&alpha, &beta, &blocks(n, &mut v));
            }
        }
        let (mut alpha, mut beta) = ([0.0; PACKED], [0.0; PACKED]);
        for k in 0..PACKED {
            alpha[k] = v.next();
            beta[k] = v.next() * 1e-4;
        }
        assert_plain(&alpha, &beta, &blocks(7, &mut v));
    }

    /// GIVEN a block with a non-finite entry where the coefficients are
    /// zero WHEN the products are taken THEN they are still the plain
    /// ones (NaN for that block), not the finite products of the groups
    /// that carry coefficients.
    #[test]
    fn a_non_finite_block_gives_the_plain_products() {
        let mut v = Values(0.7);
        let (alpha, beta) = coefficients(&without_ic(&Z_IDX), &X_IDX[..4], &mut v);
        let mut bs = blocks(4, &mut v);
        let mut row = [0.0; COLS];
        row[IC_IDX[0]] = f64::INFINITY;
        bs[2].add_row(&row);
        let (h, _) = block_dots(&alpha, &beta, &bs, &BlockSums::total(&bs));
        assert!(h[2].is_nan());
        assert!(h[1].is_finite());
        assert_plain(&alpha, &beta, &bs);
    }
}
