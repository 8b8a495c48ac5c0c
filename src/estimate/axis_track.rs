//! One axis of the segment estimator: samples in, closed blocks of IV
//! sufficient statistics out, with what a restart at a past block needs.
//!
//! Per sample: the basis filters of the reference (continuous over the
//! flight), the reference-model sums of the segment (until its last
//! refit), and the current [`Pass`] adding a row to the open block. The
//! last `raw_keep` samples and the basis state at each block boundary
//! within them are kept, so that a segment can be restarted at a past
//! block (a change found by the scan starts the new segment at the change,
//! not at its detection) by running a fresh pass over them.
//!
//! The instrument model is refitted on the segment's own data at the ages
//! in `refit_blocks` (10, 20 and 40 s by default), and each refit
//! recomputes the segment's blocks with it from the kept samples, so that
//! no block keeps the poor instruments of the first seconds; after the
//! last refit the model is final for the segment. Until an axis has a
//! model (the first seconds of the first flight) samples are only kept.

use super::basis_bank::BasisBank;
use super::blocks::{BlockSums, InstrumentModel, Pass, ReferenceGram, initial_condition_energy};
use super::iv::clipped_denominator;
use super::segment_solve::{RunOptions, RunRatio, ratio_over, ratio_over_total};
use crate::error::Result;
use crate::model::LateralModel;
use std::collections::VecDeque;

/// The reference-model sums take every `DECIMATE`-th sample: 17 coefficients
/// need no more (the Monte Carlo RMSE did not move), and these sums were a
/// fifth of a replay's time.
const DECIMATE: u64 = 2;
/// Blocks between fresh sums of the running total.
const RESUM: usize = 64;
/// Refits of the default schedule (`estimator.instrument_refits`): they
/// always replace the instrument model; a later one must not weaken the
/// instruments ([`AxisTrack`]'s refit).
pub const DEFAULT_REFITS: usize = 3;

/// Settings of one axis track.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackConfig {
    /// Sample time, s.
    pub ts: f64,
    /// Samples per block.
    pub block_len: usize,
    /// Samples kept for restarts.
    pub raw_keep: usize,
    /// Blocks kept in a segment at most (the oldest go first).
    pub max_blocks: usize,
    /// Segment ages, in blocks, at which the instrument model is refitted.
    pub refit_blocks: Vec<usize>,
    /// Time constants of the reference-model basis, s.
    pub basis_time_constants_s: Vec<f64>,
    /// Prefilter clip time constant, s.
    pub clip_tau_s: f64,
    /// Model a constant (bias-robust IV).
    pub bias_term: bool,
    /// Neighbouring blocks in the empirical variance.
    pub hac_lags: usize,
}

/// One axis.
#[derive(Debug, Clone)]
pub struct AxisTrack {
    cfg: TrackConfig,
    model_eq: LateralModel,
    bank: BasisBank,
    phi: Vec<f64>,
    /// `(gyro, accel, reference)` of the last `raw_keep` samples.
    raw: VecDeque<[f64; 3]>,
    /// Flight sample index of `raw[0]`.
    raw_start: u64,
    /// `(flight block index, basis state at its first sample)`.
    boundaries: VecDeque<(u64, BasisBank)>,
    gram: ReferenceGram,
    model: Option<InstrumentModel>,
    pass: Option<Pass>,
    /// Flight block index the pass started at (with the current prefilter).
    pass_start: Option<u64>,
    a_r: Vec<f64>,
    ic_energy: f64,
    /// Closed blocks; the segment is the last `max_blocks` of them.
    blocks: Vec<BlockSums>,
    /// The sum of the segment's blocks, kept running (added up afresh every
    /// `RESUM` blocks so that rounding cannot drift).
    sum: BlockSums,
    since_resum: usize,
    open: BlockSums,
    in_block: usize,
    /// Flight block index of `blocks[0]` and of the segment's first block.
    first_block: u64,
    segment_block: u64,
    /// Flight sample index of the next sample.
    sample: u64,
}

impl AxisTrack {
    /// A track at the start of a flight, with an instrument model carried
    /// over from an earlier flight or segment, if any.
    pub fn new(cfg: TrackConfig, model: Option<InstrumentModel>, a: Option<f64>) -> Result<Self> {
        let bank = BasisBank::new(&cfg.basis_time_constants_s, cfg.ts)?;
        let model_eq = LateralModel::new(cfg.ts);
        let a_r = clipped_denominator(&model_eq, a, (-cfg.ts / cfg.clip_tau_s).exp());
        let pass = model.clone().map(|m| Pass::new(m, &a_r)).transpose()?;
        let pass_start = pass.as_ref().map(|_| 0);
        Ok(Self {
            phi: vec![0.0; bank.len()],
            gram: ReferenceGram::new(bank.len()),
            ic_energy: initial_condition_energy(&a_r),
            bank,
            model_eq,
            raw: VecDeque::with_capacity(cfg.raw_keep + 1),
            raw_start: 0,
            boundaries: VecDeque::new(),
            model,
            pass,
            pass_start,
            a_r,
            blocks: Vec::new(),
            sum: BlockSums::default(),
            since_resum: 0,
            open: BlockSums::default(),
            in_block: 0,
            first_block: 0,
            segment_block: 0,
            sample: 0,
            cfg,
        })
    }

    /// The solve options of this axis.
    pub fn run_options(&self, kappa: Option<f64>) -> RunOptions {
        RunOptions {
            bias_term: self.cfg.bias_term,
            ic_energy: self.ic_energy,
            hac_lags: self.cfg.hac_lags,
            kappa,
        }
    }

    /// The instrument model in use.
    pub fn model(&self) -> Option<&InstrumentModel> {
        self.model.as_ref()
    }

    /// Closed blocks of the current segment (at most `max_blocks`, the newest).
    pub fn blocks(&self) -> &[BlockSums] {
        &self.blocks[self.blocks.len().saturating_sub(self.cfg.max_blocks)..]
    }

    /// Flight block index of the first block of [`Self::blocks`].
    pub fn first_block(&self) -> u64 {
        self.first_block + self.blocks.len().saturating_sub(self.cfg.max_blocks) as u64
    }

    /// One sample; true when it closed a block.
    pub fn push(&mut self, gyro: f64, accel: f64, reference: f64) -> bool {
        if self.in_block == 0 {
            let idx = self.sample / self.cfg.block_len as u64;
            self.boundaries.push_back((idx, self.bank.clone()));
        }
        self.bank.step(reference, &mut self.phi);
        self.raw.push_back([gyro, accel, reference]);
        while self.raw.len() > self.cfg.raw_keep {
            self.raw.pop_front();
            self.raw_start += 1;
        }
        let oldest_block = self.raw_start.div_ceil(self.cfg.block_len as u64);
        while self.boundaries.front().is_some_and(|b| b.0 < oldest_block) {
            self.boundaries.pop_front();
        }
        if self.sample % DECIMATE == 0 && self.collecting() {
            self.gram.add(&self.phi, gyro, accel);
        }
        if let Some(p) = self.pass.as_mut() {
            p.push(gyro, accel, &self.phi, &mut self.open);
        }
        self.sample += 1;
        self.in_block += 1;
        if self.in_block < self.cfg.block_len {
            return false;
        }
        self.in_block = 0;
        if self.pass.is_some() {
            let b = std::mem::take(&mut self.open);
            self.sum.add(&b);
            self.blocks.push(b);
            if self.blocks.len() > self.cfg.max_blocks {
                // the block that just left the segment
                let gone = self.blocks[self.blocks.len() - self.cfg.max_blocks - 1];
                self.sum.subtract(&gone);
            }
            self.since_resum += 1;
            if self.since_resum >= RESUM {
                self.resum();
            }
        }
        // amortised trimming: the slice in use is the last max_blocks
        if self.blocks.len() > self.cfg.max_blocks + 64 {
            let cut = self.blocks.len() - self.cfg.max_blocks;
            self.blocks.drain(..cut);
            self.first_block += cut as u64;
        }
        self.refit_if_due();
        true
    }

    /// The reference-model sums are kept until the last refit age.
    fn collecting(&self) -> bool {
        let last = self.cfg.refit_blocks.last().copied().unwrap_or(0);
        self.age_blocks_with_open() < last
    }

    fn age_blocks_with_open(&self) -> usize {
        (self.sample / self.cfg.block_len as u64).saturating_sub(self.segment_block) as usize
    }

    /// At a refit age: the reference model from the segment's own data,
    /// and the segment's blocks recomputed with it from the kept samples
    /// (the refresh: instruments fitted on 10 s of data are poor ones, and
    /// blocks left with them cost 40 % in RMSE on the paper scenario).
    ///
    /// A refit after the first [`DEFAULT_REFITS`] (more refits than
    /// the default, `estimator.instrument_refits`) is kept only where it
    /// does not weaken the instruments: the segment's block-based variance
    /// of the ratio (the larger of the sandwich and the empirical one, no
    /// noise scale) with the new model is no larger than with the old one.
    /// On real flights a later refit cut some axes' sd by a factor 3 to 12
    /// and raised others' by 4 (docs/real-flights.md).
    fn refit_if_due(&mut self) {
        let age = self.age_blocks_with_open();
        let Some(index) = self.cfg.refit_blocks.iter().position(|&b| b == age) else {
            return;
        };
        let Ok(model) = self.gram.fit() else {
            return;
        };
        let before = if index >= DEFAULT_REFITS {
            match self.block_var() {
                Some(v) => Some(v),
                // no solve with the old model: keep it
                None => return,
            }
        } else {
            None
        };
        let previous = self.model.replace(model);
        let start = self.segment_block;
        if self.restart_pass(start, false).is_err() {
            self.model = previous;
            return;
        }
        if let Some(before) = before
            && self.block_var().is_none_or(|after| after > before)
        {
            let refitted = std::mem::replace(&mut self.model, previous);
            if self.restart_pass(start, false).is_err() {
                // a failed pass leaves the blocks as they were: the refit's
                self.model = refitted;
            }
        }
    }

    /// The block-based variance of the ratio over the segment's blocks.
    fn block_var(&self) -> Option<f64> {
        let n = self.blocks().len();
        self.ratio(0, n, None).ok().map(|r| r.var)
    }

    /// Restarts the segment at flight block `block` (a change found
    /// there): a fresh pass over the kept samples from that block on, with
    /// the current instrument model and the prefilter for ratio `a`.
    pub fn restart_at(&mut self, block: u64, a: Option<f64>) -> Result<()> {
        self.a_r = clipped_denominator(
            &self.model_eq,
            a,
            (-self.cfg.ts / self.cfg.clip_tau_s).exp(),
        );
        self.ic_energy = initial_condition_energy(&self.a_r);
        self.segment_block = block;
        self.gram = ReferenceGram::new(self.bank.len());
        // the pass under way has the old prefilter: none of its sums are a
        // new pass's, whether or not this restart succeeds
        self.pass_start = None;
        self.restart_pass(block, true)
    }

    /// A fresh pass from flight block `block` over the kept samples;
    /// `collect`: they also go into the (new) reference-model sums.
    fn restart_pass(&mut self, block: u64, collect: bool) -> Result<()> {
        let Some(model) = self.model.clone() else {
            return Ok(());
        };
        let bl = self.cfg.block_len as u64;
        let Some((_, bank)) = self.boundaries.iter().find(|b| b.0 == block) else {
            return Err(crate::error::EstimateError::InvalidArgument(format!(
                "block {block} is no longer kept"
            )));
        };
        let mut bank = bank.clone();
        let mut pass = Pass::new(model, &self.a_r)?;
        let from = (block * bl - self.raw_start) as usize;
        let collect_until = self.cfg.refit_blocks.last().copied().unwrap_or(0) as u64;
        let old = self.model_free_sums(block, collect);
        if let Some((blocks, _)) = &old {
            self.blocks.reserve(blocks.len() + 1);
        }
        self.blocks.clear();
        self.first_block = block;
        let mut open = BlockSums::default();
        let mut phi = vec![0.0; bank.len()];
        for (k, s) in self.raw.iter().enumerate().skip(from) {
            bank.step(s[2], &mut phi);
            let idx = self.raw_start + k as u64;
            if collect && idx % DECIMATE == 0 && idx / bl - block < collect_until {
                self.gram.add(&phi, s[0], s[1]);
            }
            if old.is_some() {
                pass.push_model_part(s[0], s[1], &phi, &mut open);
            } else {
                pass.push(s[0], s[1], &phi, &mut open);
            }
            if (idx + 1) % bl == 0 {
                self.blocks.push(std::mem::take(&mut open));
            }
        }
        if let Some((blocks, old_open)) = old {
            for (b, o) in self.blocks.iter_mut().zip(&blocks) {
                b.copy_model_free(o);
            }
            open.copy_model_free(&old_open);
        }
        self.open = open;
        self.pass = Some(pass);
        self.pass_start = Some(block);
        self.resum();
        Ok(())
    }

    /// For a refit's pass from flight block `block`: the blocks and the
    /// open block of the pass under way, when that pass started at `block`
    /// with the same prefilter (no restart since, `collect` false) and
    /// holds every block the new pass closes. Their entries that do not
    /// depend on the instrument model are then the new pass's bit for bit
    /// (the same columns from the same samples and filter start), so the
    /// new pass sums only the model's entries
    /// ([`Pass::push_model_part`]); refits were a quarter of a replay.
    fn model_free_sums(
        &mut self,
        block: u64,
        collect: bool,
    ) -> Option<(Vec<BlockSums>, BlockSums)> {
        let closed = (self.sample / self.cfg.block_len as u64).checked_sub(block)?;
        let same_pass = !collect
            && self.pass.is_some()
            && self.pass_start == Some(block)
            && self.first_block == block
            && self.blocks.len() as u64 == closed;
        same_pass.then(|| (std::mem::take(&mut self.blocks), self.open))
    }

    fn resum(&mut self) {
        self.sum = BlockSums::total(self.blocks());
        self.since_resum = 0;
    }

    /// The IV ratio over blocks `lo..hi` of [`Self::blocks`].
    pub fn ratio(&self, lo: usize, hi: usize, kappa: Option<f64>) -> Result<RunRatio> {
        let blocks = &self.blocks()[lo..hi];
        let opts = self.run_options(kappa);
        if lo == 0 && hi == self.blocks().len() {
            ratio_over_total(blocks, &self.sum, &self.model_eq, &opts)
        } else {
            ratio_over(blocks, &self.model_eq, &opts)
        }
    }

    /// The LS ratio and its variance over the segment.
    pub fn ls_ratio(&self) -> Result<(f64, f64)> {
        super::segment_solve::ls_ratio_over(self.blocks(), &self.model_eq, &self.run_options(None))
    }

    /// The paper IV (no constant) over the segment.
    pub fn paper_ratio(&self, kappa: Option<f64>) -> Result<RunRatio> {
        let mut o = self.run_options(kappa);
        o.bias_term = false;
        ratio_over(self.blocks(), &self.model_eq, &o)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimate::iv::default_basis;
    use crate::sim::{Scenario, simulate};

    /// GIVEN a track past its refits (which summed only the instrument
    /// model's entries and took the rest from the pass under way) WHEN its
    /// segment is recomputed by a whole pass with the same model THEN the
    /// blocks, the open block and the running sum are the same bit for bit.
    #[test]
    fn refits_that_reuse_the_model_free_sums_equal_whole_passes() {
        let s = Scenario::paper(0.455, 7);
        let f = simulate(&s);
        let cfg = TrackConfig {
            ts: s.ts,
            block_len: 100,
            raw_keep: 62 * 200,
            max_blocks: 1200,
            refit_blocks: vec![20, 40, 80],
            basis_time_constants_s: default_basis(),
            clip_tau_s: 0.5,
            bias_term: true,
            hac_lags: 20,
        };
        let mut track = AxisTrack::new(cfg, None, None).unwrap();
        // 45.37 s: past the last refit, a block open
        for t in 0..9074 {
            track.push(f.roll.gyro[t], f.roll.accel[t], f.roll.reference[t]);
        }
        assert!(track.model().is_some());
        assert_eq!(track.pass_start, Some(0));
        assert!(track.open.rows > 0);
        let mut whole = track.clone();
        whole.pass_start = None;
        whole.restart_pass(0, false).unwrap();
        assert_eq!(whole.blocks.len(), 90);
        assert_eq!(whole.blocks, track.blocks);
        assert_eq!(whole.open, track.open);
        assert_eq!(whole.sum, track.sum);
    }
}
