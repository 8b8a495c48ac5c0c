//! The orthonormal basis filters of [`crate::signal::obf`], one sample at
//! a time (the same arithmetic as [`crate::signal::obf::basis_signals`]).
//!
//! Section `i` of the chain, with pole `p_i`, input `c_i` (`c_0 = x`) and
//! state `s_i` (its previous output before the gain):
//!
//! ```text
//! s_i(t)     = p_i s_i(t-1) + c_i(t-1)          (q^-1 / (1 - p_i q^-1))
//! phi_i(t)   = sqrt(1 - p_i^2) s_i(t)
//! c_i+1(t)   = (1 - p_i^2) s_i(t) - p_i c_i(t)  (the all-pass to the next section)
//! ```
//!
//! Only the last line runs along the chain: `s_i(t)` needs the previous
//! sample's state alone. So the bank is kept as one array per quantity
//! (structure of arrays) and a step computes `s`, `phi` and the products
//! `(1 - p_i^2) s_i(t)` for every section in loops the compiler vectorises,
//! and then walks the chain with one product and one subtraction a
//! section. Every value is the same IEEE operation on the same operands as
//! the section-by-section loop, so the signals are bit for bit those of
//! [`crate::signal::obf::basis_signals`]. (The section-by-section loop,
//! a zip of four iterators, was about 250 instructions a sample for 16
//! poles, a seventh of a replay with estimation.)

use crate::error::Result;
use crate::signal::obf::poles_from_time_constants;
use std::sync::Arc;

/// Poles of the default basis ([`crate::estimate::iv::default_basis`]):
/// its steps take a path with every length fixed.
const DEFAULT_POLES: usize = 16;

/// The bank of basis filters with its state.
#[derive(Debug, Clone, PartialEq)]
pub struct BasisBank {
    /// The sections' constants, shared by the copies of the bank that a
    /// track keeps at block boundaries (a copy then allocates only its state).
    sections: Arc<Sections>,
    /// Per pole the previous section output `s_i(t-1)`.
    out1: Vec<f64>,
    /// Per pole the previous chain input `c_i(t-1)`.
    in1: Vec<f64>,
}

/// The constants of the sections.
#[derive(Debug, PartialEq)]
struct Sections {
    poles: Vec<f64>,
    /// Per pole `1 - p^2` (the all-pass factor).
    one_minus: Vec<f64>,
    /// Per pole `sqrt(1 - p^2)` (the section gain).
    gains: Vec<f64>,
}

impl BasisBank {
    /// The bank for the time constants `taus_s` at sample time `ts`.
    pub fn new(taus_s: &[f64], ts: f64) -> Result<Self> {
        let poles = poles_from_time_constants(taus_s, ts)?;
        let n = poles.len();
        let one_minus: Vec<f64> = poles.iter().map(|p| 1.0 - p * p).collect();
        let gains = poles.iter().map(|p| (1.0 - p * p).sqrt()).collect();
        Ok(Self {
            sections: Arc::new(Sections {
                poles,
                one_minus,
                gains,
            }),
            out1: vec![0.0; n],
            in1: vec![0.0; n],
        })
    }

    /// Number of basis signals.
    pub fn len(&self) -> usize {
        self.sections.poles.len()
    }

    /// True without poles.
    pub fn is_empty(&self) -> bool {
        self.sections.poles.is_empty()
    }

    /// Feeds one reference sample; writes the basis signals into `out`
    /// (its first [`Self::len`] entries).
    #[inline]
    pub fn step(&mut self, x: f64, out: &mut [f64]) {
        if self.len() == DEFAULT_POLES && out.len() >= DEFAULT_POLES {
            self.step_fixed::<DEFAULT_POLES>(x, out);
        } else {
            self.step_any(x, out);
        }
    }

    /// [`Self::step`] with the number of poles known at compile time, so
    /// that the independent loops are vector code without bounds checks.
    #[inline(always)]
    fn step_fixed<const N: usize>(&mut self, x: f64, out: &mut [f64]) {
        fn fixed<const N: usize>(v: &[f64]) -> &[f64; N] {
            v[..N].try_into().expect("N poles")
        }
        fn fixed_mut<const N: usize>(v: &mut [f64]) -> &mut [f64; N] {
            (&mut v[..N]).try_into().expect("N poles")
        }
        let sec = &*self.sections;
        let (p, om, g) = (
            fixed::<N>(&sec.poles),
            fixed::<N>(&sec.one_minus),
            fixed::<N>(&sec.gains),
        );
        let (s1, c1, out) = (
            fixed_mut::<N>(&mut self.out1),
            fixed_mut::<N>(&mut self.in1),
            fixed_mut::<N>(out),
        );
        // s_i(t), phi_i(t) and (1 - p_i^2) s_i(t): independent per section
        let mut cur = [0.0; N];
        for i in 0..N {
            cur[i] = p[i] * s1[i] + c1[i];
        }
        for i in 0..N {
            out[i] = g[i] * cur[i];
        }
        let mut weighted = [0.0; N];
        for i in 0..N {
            weighted[i] = om[i] * cur[i];
        }
        // the chain: c_i+1(t) = (1 - p_i^2) s_i(t) - p_i c_i(t)
        let mut chain = x;
        for i in 0..N {
            c1[i] = chain;
            chain = weighted[i] - p[i] * chain;
        }
        *s1 = cur;
    }

    /// [`Self::step`] for any number of poles, section by section.
    fn step_any(&mut self, x: f64, out: &mut [f64]) {
        let sec = &*self.sections;
        let mut chain = x;
        for i in 0..sec.poles.len().min(out.len()) {
            let p = sec.poles[i];
            let cur = p * self.out1[i] + self.in1[i];
            self.out1[i] = cur;
            self.in1[i] = chain;
            out[i] = sec.gains[i] * cur;
            chain = sec.one_minus[i] * cur - p * chain;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::obf::basis_signals;

    /// GIVEN a reference signal WHEN it is fed sample by sample THEN the
    /// signals are the batch basis's bit for bit (the same operations).
    #[test]
    fn basis_bank_is_the_batch_basis_bit_for_bit() {
        let taus = crate::estimate::iv::default_basis();
        assert_eq!(taus.len(), DEFAULT_POLES);
        same_as_batch(&taus);
        same_as_batch(&[2.0, 0.5, 0.1]);
    }

    fn same_as_batch(taus: &[f64]) {
        let x: Vec<f64> = (0..500)
            .map(|k| (k as f64 * 0.05).sin() + 0.3 * (k as f64 * 0.31).cos())
            .collect();
        let poles = poles_from_time_constants(taus, 0.005).unwrap();
        let batch = basis_signals(&x, &poles);
        let mut bank = BasisBank::new(taus, 0.005).unwrap();
        assert_eq!(bank.len(), taus.len());
        let mut out = vec![0.0; bank.len()];
        for (t, v) in x.iter().enumerate() {
            bank.step(*v, &mut out);
            for i in 0..out.len() {
                assert_eq!(out[i].to_bits(), batch[i][t].to_bits(), "{i} {t}");
            }
        }
    }
}
