//! Segments: the IV over all usable data since take-off or since the last
//! change, on every axis at once, with the change scan.
//!
//! The axes share one block clock. Every closed block, the caller asks for
//! the segment's ratios ([`SegmentTracker::ratios`]) and for the most
//! likely change in it ([`SegmentTracker::candidate`]); deciding whether
//! that change is real and worth reporting needs the drag law and is the
//! caller's (`crate::decide::change_decider`). A change splits the segment at the
//! change time ([`SegmentTracker::split`]): the new segment counts the
//! post-change data at once. A gap or a landing starts a new flight
//! ([`SegmentTracker::new_flight`]); the instrument models and the noise
//! scale `kappa` carry over.

use super::axis_track::{AxisTrack, DEFAULT_REFITS, TrackConfig};
use super::blocks::InstrumentModel;
use super::change::{AxisBlocks, CLEAN_STAT, Candidate, ScanConfig, scan, threshold_for_rate};
use super::fuse::Gaussian;
use super::noise_scale::NoiseScale;
use super::ratio::RatioEstimate;
use super::segment_solve::RunRatio;
use crate::error::{EstimateError, Result};
use crate::sample::{AxisSample, AxisView};
use std::collections::VecDeque;

/// The reference methods of one axis over a segment.
#[derive(Debug, Clone, PartialEq)]
pub struct OtherMethods {
    /// LS: the ratio, 1/s, and its variance.
    pub ls: Option<Gaussian>,
    /// The paper IV (no constant term).
    pub paper: Option<RunRatio>,
}

/// Settings of the segment estimator.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentConfig {
    /// Sample time, s.
    pub ts: f64,
    /// Block length (and decision period), s.
    pub block_s: f64,
    /// How far back the scan looks for a change time, s.
    pub window_s: f64,
    /// Shortest first segment of a flight that is published, s.
    pub min_segment_s: f64,
    /// Longest stretch of data one estimate uses, s.
    pub max_segment_s: f64,
    /// Correlation time allowed for between blocks in the empirical variance, s.
    pub hac_s: f64,
    /// Refits of the instrument model, at segment ages `min_segment_s` x
    /// 1, 2, 4, ... (at least one; those beyond the default three only
    /// within `max_segment_s`): on a
    /// long autonomous flight the first 40 s of navigation targets can
    /// make a poor model for the rest (docs/real-flights.md).
    pub instrument_refits: usize,
    /// Payload warnings per flight hour on an unchanged vehicle.
    pub false_alarms_per_hour: f64,
    /// Time constants of the reference-model basis, s.
    pub basis_time_constants_s: Vec<f64>,
    /// Prefilter clip time constant, s.
    pub clip_tau_s: f64,
}

/// Blocks a change needs after and before it (a solve over fewer blocks
/// right after a pass start is ill-conditioned: the initial-condition
/// columns take most of its information). Public: the configuration's
/// cross-key rules (`config::keys`) read them rather than retype them.
pub const MIN_AFTER: usize = 8;
const MIN_BEFORE: usize = 10;
/// IMU samples a block holds at the least (the block statistics of fewer
/// are dominated by the prefilter's start).
pub const MIN_BLOCK_SAMPLES: usize = 10;
/// Segments at least this long measure the noise scale `kappa`.
const KAPPA_BLOCKS: usize = 20;
/// Clean scans a measured noise scale waits for before it is used.
const KAPPA_DELAY: usize = 2 * MIN_AFTER;

/// The segment estimator of all axes.
#[derive(Debug, Clone)]
pub struct SegmentTracker {
    cfg: SegmentConfig,
    track: TrackConfig,
    axes: Vec<AxisTrack>,
    /// The estimates' noise scale (first measured on [`KAPPA_BLOCKS`]).
    kappa: NoiseScale,
    /// The change scan's (first measured at the last refit's age:
    /// [`super::noise_scale`]); until it is in, the scan tests with
    /// [`Self::kappa`] as a measured scale.
    scan_kappa: NoiseScale,
    last_a: Vec<Option<f64>>,
    scan: ScanConfig,
    threshold: f64,
    /// Start time of each flight block still kept, from `times_first`.
    times: VecDeque<f64>,
    times_first: u64,
    block: u64,
    in_block: usize,
    /// The current segment follows a detected change.
    after_change: bool,
}

impl SegmentTracker {
    /// A tracker for `axes` axes.
    pub fn new(cfg: SegmentConfig, axes: usize) -> Result<Self> {
        let ok = cfg.ts > 0.0
            && cfg.block_s >= MIN_BLOCK_SAMPLES as f64 * cfg.ts
            && cfg.window_s >= cfg.block_s * (MIN_AFTER + 1) as f64
            && cfg.max_segment_s >= cfg.window_s
            && cfg.min_segment_s >= cfg.block_s * MIN_AFTER as f64
            && cfg.false_alarms_per_hour > 0.0
            && cfg.hac_s >= 0.0;
        if !ok || axes == 0 {
            return Err(EstimateError::InvalidArgument(format!(
                "segment settings {cfg:?} for {axes} axes"
            )));
        }
        let block_len = (cfg.block_s / cfg.ts).round() as usize;
        let first_refit = (cfg.min_segment_s / cfg.block_s).round() as usize;
        let max_blocks = (cfg.max_segment_s / cfg.block_s).round() as usize;
        let refit_blocks: Vec<usize> = (0..cfg.instrument_refits.clamp(1, 16))
            .map(|k| first_refit << k)
            .enumerate()
            .filter(|&(k, age)| k < DEFAULT_REFITS || age <= max_blocks)
            .map(|(_, age)| age)
            .collect();
        // samples are kept for the last refresh and for a restart at the oldest
        // candidate change time
        let last_refit_s = *refit_blocks.last().unwrap_or(&0) as f64 * cfg.block_s;
        let keep_s = cfg.window_s.max(last_refit_s) + 2.0 * cfg.block_s;
        let track = TrackConfig {
            ts: cfg.ts,
            block_len,
            raw_keep: (keep_s / cfg.ts).ceil() as usize,
            max_blocks,
            refit_blocks,
            basis_time_constants_s: cfg.basis_time_constants_s.clone(),
            clip_tau_s: cfg.clip_tau_s,
            bias_term: true,
            hac_lags: (cfg.hac_s / cfg.block_s).round() as usize,
        };
        let mut scan = ScanConfig {
            window_blocks: (cfg.window_s / cfg.block_s).round() as usize,
            min_after: MIN_AFTER,
            min_before: MIN_BEFORE,
            robust_from: 0.0,
        };
        let threshold = threshold_for_rate(cfg.false_alarms_per_hour, &scan, cfg.block_s);
        scan.robust_from = CLEAN_STAT.min(threshold);
        // the scan's first scale waits for the default schedule's last
        // refit (40 s); a later, optional one (`instrument_refits` > 3)
        // would leave the scan on the Student tail twice as long (the
        // paper scenario's +55 g warnings: 3 of 10 instead of 9 of 10)
        let scan_first = track.refit_blocks.len().min(DEFAULT_REFITS);
        let last_refit = scan_first
            .checked_sub(1)
            .map_or(0, |i| track.refit_blocks[i]);
        let tracks = (0..axes)
            .map(|_| AxisTrack::new(track.clone(), None, None))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            axes: tracks,
            kappa: NoiseScale::new(axes, KAPPA_BLOCKS, KAPPA_BLOCKS, KAPPA_DELAY),
            scan_kappa: NoiseScale::new(axes, last_refit, KAPPA_BLOCKS, KAPPA_DELAY),
            last_a: vec![None; axes],
            track,
            scan,
            threshold,
            times: VecDeque::new(),
            times_first: 0,
            block: 0,
            in_block: 0,
            after_change: false,
            cfg,
        })
    }

    /// The statistic a change must exceed (chi-square scale).
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// A new flight (a gap or a landing): the segment ends, models stay.
    pub fn new_flight(&mut self) {
        let models: Vec<Option<InstrumentModel>> =
            self.axes.iter().map(|a| a.model().cloned()).collect();
        self.axes = models
            .into_iter()
            .zip(&self.last_a)
            .filter_map(|(m, a)| AxisTrack::new(self.track.clone(), m, *a).ok())
            .collect();
        self.times.clear();
        self.times_first = 0;
        self.kappa.drop_pending();
        self.scan_kappa.drop_pending();
        self.block = 0;
        self.in_block = 0;
        self.after_change = false;
    }

    /// One sample of every axis at time `t_s`; true when it closed a block.
    pub fn push(&mut self, t_s: f64, samples: &[AxisSample]) -> bool {
        if self.in_block == 0 {
            self.times.push_back(t_s);
            let keep = self.track.max_blocks + 64;
            while self.times.len() > keep {
                self.times.pop_front();
                self.times_first += 1;
            }
        }
        let mut closed = false;
        for (track, s) in self.axes.iter_mut().zip(samples) {
            closed |= track.push(s.gyro, s.accel, s.reference);
        }
        self.in_block += 1;
        if self.in_block == self.track.block_len {
            self.in_block = 0;
            self.block += 1;
        }
        closed
    }

    /// Samples until the open block closes (the next decision).
    pub fn samples_to_block_end(&self) -> usize {
        self.track.block_len - self.in_block
    }

    /// Blocks in the current segment (of the axes that have any).
    pub fn blocks(&self) -> usize {
        self.axes
            .iter()
            .map(|a| a.blocks().len())
            .max()
            .unwrap_or(0)
    }

    /// True once the segment is long enough to publish: the first segment
    /// of a flight after `min_segment_s`, one that follows a change at once.
    pub fn publishable(&self) -> bool {
        let min = if self.after_change {
            MIN_AFTER
        } else {
            (self.cfg.min_segment_s / self.cfg.block_s).round() as usize
        };
        self.blocks() >= min
    }

    /// The current segment follows a detected change.
    pub fn after_change(&self) -> bool {
        self.after_change
    }

    /// Start time of block `i` of the current segment, s.
    pub fn block_start_s(&self, i: usize) -> Option<f64> {
        let lead = self.lead()?;
        let idx = lead.first_block() + i as u64;
        idx.checked_sub(self.times_first)
            .and_then(|k| self.times.get(k as usize).copied())
    }

    fn lead(&self) -> Option<&AxisTrack> {
        self.axes.iter().max_by_key(|a| a.blocks().len())
    }

    /// The IV ratio per axis over the current segment.
    /// Axes tracked.
    pub fn axes(&self) -> usize {
        self.axes.len()
    }

    /// The ratio of every axis over the whole segment.
    pub fn ratios(&self) -> Vec<Option<RunRatio>> {
        let n = self.blocks();
        (0..self.axes.len())
            .map(|i| self.ratio_between(i, 0, n))
            .collect()
    }

    /// Learns from the segment's ratios: the ratio for the next
    /// prefilter, and the noise scale `kappa` of the model-based variance,
    /// the larger of the block sandwich and the empirical variance over
    /// the white-noise one, on a segment of at least 20 blocks. The
    /// larger, not their mean: on the mismatch vehicle each alone states
    /// too small a spread of the ratio (sd of error / sd 1.08 with the
    /// sandwich, 1.39 with the empirical variance, 1.03 with the stated
    /// largest; `examples/sd_check.rs --components`, docs/results.md).
    ///
    /// A change inside the segment inflates that scale fourfold, and with
    /// it the variance the scan tests against; and the scan cannot see a
    /// change in the last `MIN_AFTER` blocks. So a new scale is taken only
    /// `KAPPA_DELAY` blocks after it was measured, when every scan since
    /// then was `clean` (no candidate at three sd). The first scale of a
    /// flight is taken at once: without it there is no scan to say
    /// "clean" (a prior of the paper scenario's value instead let a
    /// mismatched vehicle raise 26 false warnings in 100 flights: too small
    /// a scale never looks clean enough to be corrected). `clean` judges
    /// both scales alike (a caller that runs no scan); the pipeline's is
    /// [`Self::learn_from_scan`].
    pub fn learn(&mut self, ratios: &[Option<RunRatio>], clean: bool) {
        self.learn_each(ratios, clean, clean);
    }

    /// [`Self::learn`] after the scan `c` of these ratios: each scale
    /// learns from scans at its own variance. The scan's scale from `c`
    /// itself; the estimates' from a scan at their scale, as known (the
    /// scan itself tests another one, or this one as measured). Judged by
    /// the scan's scale instead, the estimates' took other values (a
    /// scale on 40 blocks is often lower than the largest of those on 20
    /// and more, so fewer scans were clean), and LAND NOW on +127 g came
    /// at a median of 13.0 s over 60 flights, against 12.0 s with the
    /// estimates' scale judged as before (docs/results.md).
    pub fn learn_from_scan(&mut self, ratios: &[Option<RunRatio>], c: Option<&Candidate>) {
        let clean = |c: Option<&Candidate>| c.is_none_or(|c| c.stat < CLEAN_STAT);
        let scan_clean = clean(c);
        let own = |i: usize| Some((self.kappa.largest_recent(i)?, None));
        let same = (0..ratios.len()).all(|i| self.scan_scale(i) == own(i));
        let estimates_clean = if same {
            scan_clean
        } else {
            clean(self.candidate_at(ratios, own).as_ref())
        };
        self.learn_each(ratios, estimates_clean, scan_clean);
    }

    fn learn_each(&mut self, ratios: &[Option<RunRatio>], estimates_clean: bool, scan_clean: bool) {
        let n = self.blocks();
        let scales: Vec<Option<(f64, f64)>> = ratios
            .iter()
            .map(|r| {
                let r = r.as_ref()?;
                (r.var_white > 0.0)
                    .then(|| (r.var_sandwich.max(r.var_empirical) / r.var_white, r.a))
            })
            .collect();
        for (i, r) in ratios.iter().enumerate() {
            if let Some(r) = r {
                self.last_a[i] = Some(r.a);
            }
        }
        self.kappa.learn(&scales, n, estimates_clean);
        self.scan_kappa.learn(&scales, n, scan_clean);
    }

    /// The noise scale the scan tests axis `i` with, and its degrees of
    /// freedom if it is to be tested as measured: the largest of the scan's
    /// last scales that came due (the empirical variance's own scatter,
    /// about a third at 100 blocks, must not set the scan's variance at a
    /// low point: a 6-sd false change on a 10-minute flight came from a
    /// scale at half the segment's stated variance; a scale too small is
    /// also replaced, split by split, by the blocks' own median scale:
    /// [`super::change`]'s module docs). Before the scan's first scale is
    /// in, the estimates' largest, measured on at least [`KAPPA_BLOCKS`]
    /// blocks: so many degrees of freedom, the fewest it can rest on. (The
    /// estimates themselves use the latest scale: with the largest, LAND
    /// NOW came 3 s later.)
    fn scan_scale(&self, i: usize) -> Option<(f64, Option<f64>)> {
        match self.scan_kappa.largest_recent(i) {
            Some(k) => Some((k, None)),
            None => Some((self.kappa.largest_recent(i)?, Some(KAPPA_BLOCKS as f64))),
        }
    }

    /// Axis `i` over blocks `lo..hi` of the segment (None: no estimate).
    /// After a split the model-based variance takes the scale carried over
    /// in proportion to the run's ratio ([`NoiseScale::latest_at`]): the
    /// solve is made with the scale as measured (the scale of eq. 10's
    /// weight does not move the ratio), its model-based variance and the
    /// stated largest then rescaled.
    pub fn ratio_between(&self, i: usize, lo: usize, hi: usize) -> Option<RunRatio> {
        let track = &self.axes[i];
        let n = track.blocks().len();
        if n != self.blocks() || hi > n || hi < lo + MIN_AFTER {
            return None;
        }
        let kappa = self.kappa.latest(i);
        let r = track.ratio(lo, hi, kappa).ok()?;
        Some(match (kappa, self.kappa.latest_at(i, r.a)) {
            (Some(k), Some(carried)) if carried != k => r.rescaled(k, carried),
            _ => r,
        })
    }

    /// The most likely change in the current segment, given its ratios;
    /// `parts` of the answer are per axis of `ratios`. No scan before the
    /// noise scale is known on every axis with a ratio.
    pub fn candidate(&self, ratios: &[Option<RunRatio>]) -> Option<Candidate> {
        self.candidate_at(ratios, |i| self.scan_scale(i))
    }

    /// [`Self::candidate`] with the noise scale (and its degrees of
    /// freedom, if measured) of each axis from `scale`.
    fn candidate_at(
        &self,
        ratios: &[Option<RunRatio>],
        scale: impl Fn(usize) -> Option<(f64, Option<f64>)>,
    ) -> Option<Candidate> {
        let present: Vec<usize> = (0..ratios.len()).filter(|i| ratios[*i].is_some()).collect();
        let axes: Vec<AxisBlocks<'_>> = present
            .iter()
            .map(|i| {
                let r = ratios[*i].as_ref()?;
                let (kappa, scale_dof) = scale(*i)?;
                Some(AxisBlocks {
                    a: r.a,
                    influence: &r.influence,
                    information: &r.information,
                    var_floor: r.var_white * kappa,
                    robust: true,
                    scale_dof,
                })
            })
            .collect::<Option<Vec<_>>>()?;
        let mut c = scan(&axes, &self.scan)?;
        let mut parts = vec![None; ratios.len()];
        for (k, i) in present.iter().enumerate() {
            parts[*i] = c.parts[k];
        }
        c.parts = parts;
        Some(c)
    }

    /// Splits the segment before its block `at`: the new segment starts
    /// there.
    pub fn split(&mut self, at: usize) -> Result<()> {
        let Some(lead) = self.lead() else {
            return Ok(());
        };
        let block = lead.first_block() + at as u64;
        for (track, a) in self.axes.iter_mut().zip(&self.last_a) {
            track.restart_at(block, *a)?;
        }
        self.after_change = true;
        self.kappa.carry_over();
        self.scan_kappa.drop_pending();
        Ok(())
    }

    /// LS and the paper IV per axis over the segment (for summaries).
    pub fn other_methods(&self) -> Vec<OtherMethods> {
        self.axes
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let enough = t.blocks().len() >= 2;
                OtherMethods {
                    ls: enough
                        .then(|| t.ls_ratio().ok())
                        .flatten()
                        .map(|(a, var)| Gaussian::new(a, var)),
                    paper: enough
                        .then(|| t.paper_ratio(self.kappa.latest(i)).ok())
                        .flatten(),
                }
            })
            .collect()
    }
}

/// The segment IV over one whole axis view, as the pipeline's segment
/// estimator would end it (default settings, no change scan): for the
/// Monte Carlo's comparison with the batch IV.
pub fn estimate_view(view: &AxisView<'_>, ts: f64) -> Result<RatioEstimate> {
    view.validate(64)?;
    let defaults = super::iv::IvOptions::bias_robust();
    let cfg = SegmentConfig {
        ts,
        block_s: 1.0,
        window_s: 60.0,
        min_segment_s: 10.0,
        max_segment_s: 3600.0,
        hac_s: 10.0,
        instrument_refits: DEFAULT_REFITS,
        false_alarms_per_hour: 0.01,
        basis_time_constants_s: defaults.basis_time_constants_s,
        clip_tau_s: 0.5,
    };
    let mut t = SegmentTracker::new(cfg, 1)?;
    for k in 0..view.len() {
        let s = AxisSample {
            gyro: view.gyro[k],
            accel: view.accel[k],
            reference: view.reference[k],
        };
        if t.push(k as f64 * ts, &[s]) {
            let r = t.ratios();
            t.learn(&r, true);
        }
    }
    let r = t.ratios().pop().flatten().ok_or(EstimateError::TooShort {
        needed: 10,
        got: t.blocks(),
    })?;
    Ok(r.as_estimate())
}
