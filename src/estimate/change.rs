//! The change scan: did the ratio change inside the current segment, and
//! when?
//!
//! Pure and scalar: per axis, the influence `h_b` of each block on the
//! segment's ratio and its share `i_b` of the information
//! ([`super::segment_solve`]). Splitting the segment before block `j`, the
//! two parts' ratios are, to first order, `a + H / I` with `H`, `I` the
//! sums of `h`, `i` over each part (`H_before = -H_after`). Per candidate
//! `j` and axis the relative change is
//!
//! ```text
//! r_j = (H_a / I_a - H_b / I_b) / a,     V_j = (v / I_a + v / I_b) / a^2
//! ```
//!
//! with `v` the segment's model-based variance of `a`: the white-noise IV
//! variance scaled by the noise scale `kappa` that a change-free stretch
//! of the flight measured (the larger of its block sandwich and its
//! empirical variance, so that model mismatch seen there counts here).
//! Neither the segment's own sandwich nor the parts' own scatter is used:
//! a change inside the segment inflates the first fourfold (measured on a
//! +127 g pick-up), and the second has a handful of degrees of freedom in
//! a part of five blocks. Axes are fused by inverse variance and the
//! statistic is `T_j = r_j^2 / V_j`: a two-segment GLR with known variance,
//! scanned over the candidate change times of the last `window` blocks,
//! every block. The pooling and `T` are [`super::pooled_change`]'s, the
//! same statistic the pipeline confirms a split and compares two flights
//! with; only the parts differ (here first-order offsets from the
//! segment's ratio `a`, which is also the reference `c_i`).
//!
//! `v` is measured, and a measured scale can come out low: the first scale
//! of a flight is taken on 20 blocks, and one three to ten times too small
//! makes every later scan look unclean, so that no larger scale ever comes
//! due and the small one stays (a lock: it raised the payload warnings of
//! the null-rate run in docs/results.md, at statistics 30 to 67). So each
//! split is also tested against the blocks' own scale about the two parts'
//! ratios, which the split's own hypothesis leaves change-free:
//!
//! ```text
//! e_b = h_b - i_b d_p(b),     v_med(j) = median_b (e_b^2 / i_b) / 0.4549
//! ```
//!
//! with `d_p(b)` the offset `H / I` of the part block `b` is in and 0.4549
//! the median of chi-square with one degree of freedom: without a change,
//! `h_b` is about normal with variance `v i_b`. A change at `j` moves each
//! part's blocks by that part's offset, which `e_b` takes out; so a real
//! change does not inflate the variance it is tested with (a change
//! elsewhere in the segment moves the median little while it is in fewer
//! than half the blocks). The median is robust but noisy (its relative sd
//! over `n` blocks is `s = 1 / (2 f 0.4549 sqrt(n)) = 2.33 / sqrt(n)`, `f`
//! the chi-square density at its median, block correlation ignored), so
//! it replaces `v` only where it exceeds it significantly:
//!
//! ```text
//! v_j = v_med(j)   if v_med(j) > v (1 + 2.326 s),   else v
//! ```
//!
//! (a one-sided test at 1 %). A `v` of the right size keeps the scan's
//! power, a `v` several times too small is replaced at once. Taking the
//! larger of the two always cost detection (docs/segments.sh detect1: a
//! +55 g pick-up warned at a median of 18 s, was 15 s; +127 g at worst
//! 14 s, was 10 s), and so did the test at 5 % (one +55 g flight of 20
//! warned 3 s later).
//!
//! While the segment tracker has no scale of its own for the scan yet
//! (the first 40 s after start-up: [`super::noise_scale`]), `v` rests on
//! a scale measured on `nu` blocks, about `chi^2_nu / nu` times the true
//! one, and `T` is then the square of a Student `t` with `nu` degrees of
//! freedom, not chi-square with one: at 5.1 sd and `nu = 20` its tail is
//! about 200 times the normal's. So such a scan reports the chi-square
//! value of the same tail, by Wallace's approximation of `t`
//!
//! ```text
//! T_known = z^2,     z = (8 nu + 1) / (8 nu + 3) sqrt(nu ln(1 + T / nu))
//! ```
//!
//! (its normal tail is the exact Student tail or up to 11 % above it, the
//! side of fewer alarms, for `nu` 10 to 40 and `T` up to 90; 4 % at `nu =
//! 20` and `T = 57.5`: `a_measured_scale_maps_to_the_same_tail`), with
//! `nu` the fewest over the fused axes (Welch-Satterthwaite's lies between
//! the fewest and their sum: the fewest errs on the safe side). At `nu =
//! 20` the default threshold 26.45 asks `T` of 57.5. Once the scan's own
//! scale (on 40 blocks or more) is in, `v` is tested as known: the Student
//! tail on every scale cost the +55 g detection badly (docs/results.md),
//! and the scales on 40 blocks and more no longer lock the scan (the
//! blocks' own scale above takes the rest).
//!
//! The scan tests many change times every second, and a segment is tested
//! again every second: multiple testing. The threshold pays for it: it is
//! set for a false-alarm *rate per flight hour* with the tail of the scan's
//! maximum, `rate(b) = (3600 / block_s) C(W) b phi(b)` (`b = sqrt(T)`,
//! `phi` the normal density, `W` the candidate times per scan), whose
//! constant `C(W) = 0.19 ln W` was fitted, with a third of margin, to
//! [`null_alarm_rate`], the exact scan run on unchanged Gaussian blocks:
//! `C` measured 0.23 at `W = 5`, 0.44 to 0.60 at `W = 25` (`T` = 16 to 26,
//! 2000 h, 20 to 1694 alarms) and 0.61 to 0.71 at `W = 95`
//! (docs/results.md gives the runs).

use super::fuse::Gaussian;
use super::pooled_change::{AxisParts, pool};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Blocks after a split that locates a change (but does not decide one).
pub const MIN_LOCATE: usize = 2;

/// A part must carry this fraction of the information its length gives.
const MIN_SHARE: f64 = 0.5;

/// One axis of the current segment, as the scan sees it.
#[derive(Debug, Clone, Copy)]
pub struct AxisBlocks<'a> {
    /// The segment's ratio, 1/s.
    pub a: f64,
    /// Influence of each block, 1/s.
    pub influence: &'a [f64],
    /// Information share of each block.
    pub information: &'a [f64],
    /// The segment's model-based variance of `a`, 1/s^2.
    pub var_floor: f64,
    /// Test at the blocks' own scale about the two parts' ratios where it
    /// exceeds `var_floor` significantly (module docs).
    pub robust: bool,
    /// The degrees of freedom of the scale in `var_floor`, if it is tested
    /// as measured (module docs); None: as known.
    pub scale_dof: Option<f64>,
}

/// Which change times are scanned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanConfig {
    /// Candidate change times: within this many blocks of the end.
    pub window_blocks: usize,
    /// Blocks after a candidate, at least.
    pub min_after: usize,
    /// Blocks before a candidate, at least.
    pub min_before: usize,
    /// The blocks' own scale (robust axes) is taken only for splits whose
    /// statistic at the model scale reaches this: the lower of
    /// [`CLEAN_STAT`] and the decision threshold, below which no decision
    /// depends on a statistic (0: every split).
    pub robust_from: f64,
}

/// One axis's two parts at a candidate: ratio offsets from the segment's
/// ratio with their variances (the first-order estimates of the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Parts {
    /// `a_before - a`, 1/s.
    pub before: Gaussian,
    /// `a_after - a`, 1/s.
    pub after: Gaussian,
}

/// The most likely change in the segment.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// Index of the first block after the change.
    pub block: usize,
    /// The statistic `T` (chi-square scale).
    pub stat: f64,
    /// Relative change of the ratio, fused over axes, with its variance.
    pub rel_change: Gaussian,
    /// No split nearer the end, down to [`MIN_LOCATE`] blocks, fits
    /// better: the change time is known (a detection waits for it).
    pub settled: bool,
    /// Per axis (as given), the two parts.
    pub parts: Vec<Option<Parts>>,
}

/// Prefix sums of the influences and information shares of one axis.
struct Prefix {
    h: Vec<f64>,
    i: Vec<f64>,
}

impl Prefix {
    fn new(h: &[f64], i: &[f64]) -> Self {
        let mut p = Prefix {
            h: Vec::with_capacity(h.len() + 1),
            i: Vec::with_capacity(h.len() + 1),
        };
        let (mut a, mut b) = (0.0, 0.0);
        p.h.push(0.0);
        p.i.push(0.0);
        for (x, w) in h.iter().zip(i) {
            a += x;
            b += w;
            p.h.push(a);
            p.i.push(b);
        }
        p
    }

    /// Both parts of a split at `j` carry at least half the information
    /// their length would give at the segment's average excitation. A part
    /// flown with little manoeuvring makes a ratio estimate with heavy
    /// tails (a small denominator): an unchanged 10-minute flight gave a
    /// 6-sd "change" over 8 such blocks, which held 0.47 of their share.
    fn excited(&self, j: usize, n: usize) -> bool {
        let total = self.i[n];
        let after = (total - self.i[j]) / total;
        let before = self.i[j] / total;
        let share = (n - j) as f64 / n as f64;
        after >= MIN_SHARE * share && before >= MIN_SHARE * (1.0 - share)
    }

    /// The offset of one part `lo..hi` from the segment's ratio and its
    /// variance `v / I`.
    fn part(&self, lo: usize, hi: usize, v: f64) -> Option<Gaussian> {
        let i = self.i[hi] - self.i[lo];
        if i.is_nan() || i <= 1e-9 {
            return None;
        }
        Some(Gaussian::new((self.h[hi] - self.h[lo]) / i, v / i))
    }
}

/// Median of the chi-square distribution with one degree of freedom.
const CHI2_1_MEDIAN: f64 = 0.454_936_423_119_572_8;

/// Density of the chi-square distribution with one degree of freedom at
/// its median.
const CHI2_1_DENSITY_AT_MEDIAN: f64 = 0.471_136_251_650_563_6;

/// One-sided normal quantile of the test of `var_floor` against the
/// median scale (1 %).
const MEDIAN_Z: f64 = 2.326;

/// Fewest blocks with information the median scale is taken over.
const MEDIAN_BLOCKS: usize = 10;

/// The blocks' own scale `v_med` at a split before block `j` whose parts
/// are offset `before`, `after` from the segment's ratio (module docs).
fn block_scale(
    ax: &AxisBlocks<'_>,
    j: usize,
    before: f64,
    after: f64,
    scratch: &mut Vec<f64>,
) -> Option<(f64, f64)> {
    scratch.clear();
    scratch.extend(
        ax.influence
            .iter()
            .zip(ax.information)
            .enumerate()
            .filter(|(_, (_, i))| **i > 0.0)
            .map(|(b, (h, i))| {
                let e = h - i * if b < j { before } else { after };
                e * e / i
            }),
    );
    if scratch.len() < MEDIAN_BLOCKS {
        return None;
    }
    let n = scratch.len();
    let (_, med, _) = scratch.select_nth_unstable_by(n / 2, f64::total_cmp);
    let rel_sd = 1.0 / (2.0 * CHI2_1_DENSITY_AT_MEDIAN * CHI2_1_MEDIAN * (n as f64).sqrt());
    Some((*med / CHI2_1_MEDIAN, rel_sd))
}

/// A scan whose best candidate stays below this statistic (three sd)
/// counts as free of changes: the segment may teach its noise scale.
pub const CLEAN_STAT: f64 = 9.0;

/// The variance `v` a split before `j` is tested with on one axis, and the
/// two parts at it; the blocks' own scale only where `robust` (it costs a
/// median over the segment's blocks per split).
fn split_at(
    ax: &AxisBlocks<'_>,
    p: &Prefix,
    (j, nb): (usize, usize),
    robust: bool,
    scratch: &mut Vec<f64>,
) -> Option<(Gaussian, Gaussian)> {
    let before = p.part(0, j, 1.0)?;
    let after = p.part(j, nb, 1.0)?;
    let v = if robust && ax.robust {
        match block_scale(ax, j, before.mean, after.mean, scratch) {
            Some((m, rel_sd)) if m > ax.var_floor * (1.0 + MEDIAN_Z * rel_sd) => m,
            _ => ax.var_floor,
        }
    } else {
        ax.var_floor
    };
    Some((
        Gaussian::new(before.mean, before.var * v),
        Gaussian::new(after.mean, after.var * v),
    ))
}

/// The candidate with the largest statistic (None: no candidate time).
pub fn scan(axes: &[AxisBlocks<'_>], cfg: &ScanConfig) -> Option<Candidate> {
    let nb = axes.first()?.influence.len();
    if axes
        .iter()
        .any(|a| a.influence.len() != nb || a.information.len() != nb)
    {
        return None;
    }
    let lo = cfg.min_before.max(nb.saturating_sub(cfg.window_blocks));
    let hi = nb.checked_sub(cfg.min_after)?;
    if lo > hi {
        return None;
    }
    // candidates closer to the end only locate: a change 4 blocks ago makes
    // a split 4 blocks before it significant too, and the split must not
    // be taken there
    let hi_locate = nb.saturating_sub(MIN_LOCATE).max(hi);
    let prefixes: Vec<Prefix> = axes
        .iter()
        .map(|a| Prefix::new(a.influence, a.information))
        .collect();
    let mut best: Option<(usize, f64, Gaussian, bool)> = None;
    let mut best_any: Option<(usize, f64)> = None;
    let mut scratch = Vec::with_capacity(nb);
    // The blocks' own scale only raises a split's variance, so it only
    // lowers its statistic: a split below `robust_from` at the model scale
    // stays below it, and no decision depends on a statistic under it
    // (clean, and not significant). So the median over the blocks, the
    // scan's dearest part on a long segment, is taken only for the splits
    // above it, with decisions as if taken for every split.
    let pooled_at = |j: usize, robust: bool, scratch: &mut Vec<f64>| {
        let parts = axes
            .iter()
            .zip(&prefixes)
            .filter(|(_, p)| p.excited(j, nb))
            .filter_map(|(ax, p)| {
                let (before, after) = split_at(ax, p, (j, nb), robust, scratch)?;
                Some(AxisParts {
                    before,
                    after,
                    reference: ax.a,
                })
            });
        pool(parts)
    };
    let any_robust = axes.iter().any(|a| a.robust);
    let dof = axes.iter().filter_map(|a| a.scale_dof).reduce(f64::min);
    for j in lo..=hi_locate {
        let Some(mut pooled) = pooled_at(j, false, &mut scratch) else {
            continue;
        };
        let robust = any_robust && pooled.stat() >= cfg.robust_from;
        if robust {
            match pooled_at(j, true, &mut scratch) {
                Some(p) => pooled = p,
                None => continue,
            }
        }
        let stat = known_scale_stat(pooled.stat(), dof);
        if best_any.is_none_or(|b| stat > b.1) {
            best_any = Some((j, stat));
        }
        if j <= hi && best.is_none_or(|b| stat > b.1) {
            best = Some((j, stat, pooled.gaussian(), robust));
        }
    }
    let (j, stat, rel_change, robust) = best?;
    let settled = best_any.is_none_or(|b| b.0 == j);
    let parts = axes
        .iter()
        .zip(&prefixes)
        .map(|(ax, p)| {
            let (before, after) = split_at(ax, p, (j, nb), robust, &mut scratch)?;
            Some(Parts { before, after })
        })
        .collect();
    Some(Candidate {
        block: j,
        stat,
        rel_change,
        settled,
        parts,
    })
}

/// The chi-square value (one degree of freedom) of the tail that the
/// square of a Student `t` with `dof` degrees of freedom has beyond `stat`,
/// by Wallace's approximation (module docs); `stat` itself for a known
/// scale (None).
pub fn known_scale_stat(stat: f64, dof: Option<f64>) -> f64 {
    match dof {
        Some(nu) if nu > 0.0 && stat > 0.0 => {
            let z = (8.0 * nu + 1.0) / (8.0 * nu + 3.0) * (nu * (stat / nu).ln_1p()).sqrt();
            z * z
        }
        _ => stat,
    }
}

/// The fitted constant of the tail, `C(W) = TAIL_C ln W`.
const TAIL_C: f64 = 0.19;

/// Expected false alarms per hour of the scan at statistic threshold
/// `stat` (module docs).
pub fn alarm_rate_per_hour(stat: f64, cfg: &ScanConfig, block_s: f64) -> f64 {
    let b = stat.max(0.0).sqrt();
    let phi = (-0.5 * b * b).exp() / (2.0 * std::f64::consts::PI).sqrt();
    let w = (cfg.window_blocks.saturating_sub(cfg.min_after) as f64).max(2.0);
    (3600.0 / block_s) * TAIL_C * w.ln() * b * phi
}

/// The statistic threshold for `per_hour` false alarms per flight hour of
/// the Gaussian scan ([`alarm_rate_per_hour`]).
pub fn threshold_for_rate(per_hour: f64, cfg: &ScanConfig, block_s: f64) -> f64 {
    let (mut lo, mut hi) = (1.0f64, 400.0f64);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if alarm_rate_per_hour(mid, cfg, block_s) > per_hour {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

/// False alarms per hour of the exact scan on an unchanged vehicle:
/// Gaussian blocks of equal information, a segment that grows to
/// `max_blocks` and restarts at the change time on every alarm, as the
/// tracker does. Deterministic per seed.
pub fn null_alarm_rate(
    stat: f64,
    cfg: &ScanConfig,
    block_s: f64,
    min_blocks: usize,
    max_blocks: usize,
    hours: f64,
    seed: u64,
) -> f64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let steps = (hours * 3600.0 / block_s).round() as usize;
    let mut x: Vec<f64> = Vec::with_capacity(max_blocks + 1);
    let (mut h, mut i) = (Vec::new(), Vec::new());
    let mut alarms = 0usize;
    for _ in 0..steps {
        x.push(StandardNormal.sample(&mut rng));
        if x.len() > max_blocks {
            x.remove(0);
        }
        let n = x.len();
        if n < min_blocks {
            continue;
        }
        let mean = x.iter().sum::<f64>() / n as f64;
        h.clear();
        i.clear();
        h.extend(x.iter().map(|v| (v - mean) / n as f64));
        i.extend(std::iter::repeat_n(1.0 / n as f64, n));
        let axis = AxisBlocks {
            a: 1.0,
            influence: &h,
            information: &i,
            var_floor: 1.0 / n as f64,
            robust: false,
            scale_dof: None,
        };
        if let Some(c) = scan(&[axis], cfg)
            && c.stat > stat
            && c.settled
        {
            alarms += 1;
            x.drain(..c.block);
        }
    }
    alarms as f64 / hours
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> ScanConfig {
        ScanConfig {
            window_blocks: 30,
            min_after: 3,
            min_before: 5,
            robust_from: 0.0,
        }
    }

    /// GIVEN blocks whose ratio steps at block 40 WHEN scanned THEN the
    /// change is found there, with the right size.
    #[test]
    fn a_step_is_located_and_sized() {
        let n = 50;
        let x: Vec<f64> = (0..n)
            .map(|k| if k < 40 { 1.0 } else { 1.2 } + 0.01 * ((k * 7919 % 13) as f64 - 6.0) / 6.0)
            .collect();
        let mean = x.iter().sum::<f64>() / n as f64;
        let h: Vec<f64> = x.iter().map(|v| (v - mean) / n as f64).collect();
        let i = vec![1.0 / n as f64; n];
        let axis = AxisBlocks {
            a: mean,
            influence: &h,
            information: &i,
            var_floor: 1e-4 / n as f64,
            robust: false,
            scale_dof: None,
        };
        let c = scan(&[axis], &cfg()).unwrap();
        assert_eq!(c.block, 40);
        assert!((c.rel_change.mean * mean - 0.2).abs() < 0.01, "{c:?}");
        assert!(c.stat > 100.0);
    }

    /// GIVEN unchanged Gaussian blocks WHEN scanned for 300 h at the
    /// threshold of 0.2 alarms per hour THEN the rate is at most that (the
    /// fit errs on the safe side) and not far below it.
    #[test]
    fn threshold_keeps_its_false_alarm_rate() {
        let c = ScanConfig {
            window_blocks: 30,
            min_after: 5,
            min_before: 10,
            robust_from: 0.0,
        };
        let t = threshold_for_rate(0.2, &c, 1.0);
        assert!((alarm_rate_per_hour(t, &c, 1.0) - 0.2).abs() < 1e-6);
        let rate = null_alarm_rate(t, &c, 1.0, 10, 120, 300.0, 5);
        assert!((0.06..=0.26).contains(&rate), "{rate} per hour at T = {t}");
        assert!(threshold_for_rate(0.01, &c, 1.0) > t);
    }

    /// Unit-variance Gaussian blocks as the tracker gives them: influences
    /// about the mean, equal information (the mean's variance is `1 / n`).
    fn null_blocks(n: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let x: Vec<f64> = (0..n).map(|_| StandardNormal.sample(&mut rng)).collect();
        let mean = x.iter().sum::<f64>() / n as f64;
        let h = x.iter().map(|v| (v - mean) / n as f64).collect();
        (h, vec![1.0 / n as f64; n])
    }

    /// GIVEN unchanged blocks and a noise scale ten times too small WHEN
    /// scanned THEN the blocks' own scale replaces it: the statistic is
    /// that of the right scale, not ten times it.
    #[test]
    fn a_scale_far_too_small_is_replaced() {
        let n = 60;
        for seed in 0..20 {
            let (h, i) = null_blocks(n, seed);
            let axis = |v: f64, robust: bool| AxisBlocks {
                a: 1.0,
                influence: &h,
                information: &i,
                var_floor: v / n as f64,
                robust,
                scale_dof: None,
            };
            let right = scan(&[axis(1.0, false)], &cfg()).unwrap().stat;
            let small = scan(&[axis(0.1, false)], &cfg()).unwrap().stat;
            let robust = scan(&[axis(0.1, true)], &cfg()).unwrap().stat;
            assert!((small - 10.0 * right).abs() < 1e-9 * small);
            assert!(
                robust < 3.0 * right.max(1.0),
                "seed {seed}: {robust} against {right}"
            );
        }
    }

    /// GIVEN a step and a noise scale of the right size WHEN scanned
    /// THEN the blocks' own scale leaves it: the step's own size does not
    /// enter the variance it is tested with.
    #[test]
    fn a_step_does_not_inflate_its_variance() {
        let n = 60;
        let (h0, i) = null_blocks(n, 7);
        // +5 sd of the mean after block 50, as influences about the mean
        let step = 5.0 / (n as f64).sqrt() / 0.1;
        let x: Vec<f64> = h0
            .iter()
            .enumerate()
            .map(|(k, v)| v * n as f64 + if k >= 50 { step } else { 0.0 })
            .collect();
        let mean = x.iter().sum::<f64>() / n as f64;
        let h: Vec<f64> = x.iter().map(|v| (v - mean) / n as f64).collect();
        let axis = |robust: bool| AxisBlocks {
            a: 1.0,
            influence: &h,
            information: &i,
            var_floor: 1.0 / n as f64,
            robust,
            scale_dof: None,
        };
        let plain = scan(&[axis(false)], &cfg()).unwrap();
        let robust = scan(&[axis(true)], &cfg()).unwrap();
        assert_eq!(plain.block, 50);
        assert_eq!(robust, plain);
    }

    /// `ln Gamma(x)` for `x > 0`: Stirling's series after shifting `x`
    /// above 10 (error below 1e-12 there).
    fn ln_gamma(mut x: f64) -> f64 {
        let mut shift = 0.0;
        while x < 10.0 {
            shift -= x.ln();
            x += 1.0;
        }
        let x2 = x * x;
        shift + (x - 0.5) * x.ln() - x + 0.5 * (2.0 * std::f64::consts::PI).ln() + 1.0 / (12.0 * x)
            - 1.0 / (360.0 * x * x2)
            + 1.0 / (1260.0 * x2 * x2 * x)
    }

    /// `P(X > x)` for `X` of the density `f` on `[0, inf)` that integrates
    /// to 1/2 there: 1/2 minus Simpson's rule over `[0, x]`.
    fn upper_tail(f: impl Fn(f64) -> f64, x: f64) -> f64 {
        let n = 200_000;
        let h = x / n as f64;
        let inner: f64 = (1..n)
            .map(|k| if k % 2 == 1 { 4.0 } else { 2.0 } * f(k as f64 * h))
            .sum();
        0.5 - h / 3.0 * (f(0.0) + inner + f(x))
    }

    /// GIVEN a statistic `T = t^2` of a Student `t` with 10 to 40 degrees of
    /// freedom WHEN mapped for a measured scale THEN the normal tail beyond
    /// the mapped value's root is the exact Student tail beyond `t` or up
    /// to 11 % more (Wallace's approximation errs on the side of fewer
    /// alarms), and a known scale is left alone.
    #[test]
    fn a_measured_scale_maps_to_the_same_tail() {
        for nu in [10.0, 20.0, 40.0] {
            let c = (ln_gamma(0.5 * (nu + 1.0))
                - ln_gamma(0.5 * nu)
                - 0.5 * (nu * std::f64::consts::PI).ln())
            .exp();
            let student = |t: f64| c * (1.0 + t * t / nu).powf(-0.5 * (nu + 1.0));
            let normal = |z: f64| (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt();
            for stat in [16.0, 30.0, 57.5, 90.0] {
                let known = known_scale_stat(stat, Some(nu));
                let exact = upper_tail(student, stat.sqrt());
                let mapped = upper_tail(normal, known.sqrt());
                assert!(
                    (0.995..1.11).contains(&(mapped / exact)),
                    "nu {nu}, T {stat}: {known}, tails {mapped} against {exact}"
                );
                assert!(known < stat);
            }
        }
        assert_eq!(known_scale_stat(30.0, None), 30.0);
        let at_20 = known_scale_stat(57.5, Some(20.0));
        assert!((at_20 - 26.45).abs() < 0.3, "{at_20}");
    }

    /// GIVEN unchanged blocks WHEN scanned with the scale as measured on
    /// 20 blocks THEN the same split wins with the mapped statistic.
    #[test]
    fn a_measured_scale_keeps_the_split_and_maps_its_statistic() {
        let n = 60;
        for seed in 0..5 {
            let (h, i) = null_blocks(n, seed);
            let axis = |scale_dof| AxisBlocks {
                a: 1.0,
                influence: &h,
                information: &i,
                var_floor: 1.0 / n as f64,
                robust: false,
                scale_dof,
            };
            let known = scan(&[axis(None)], &cfg()).unwrap();
            let measured = scan(&[axis(Some(20.0)), axis(Some(40.0))], &cfg()).unwrap();
            let both = scan(&[axis(None), axis(None)], &cfg()).unwrap();
            assert_eq!(measured.block, both.block);
            assert_eq!(both.block, known.block);
            let want = known_scale_stat(both.stat, Some(20.0));
            assert!((measured.stat - want).abs() < 1e-9 * want.max(1.0));
        }
    }

    #[test]
    fn too_few_blocks_give_no_candidate() {
        let h = [0.0; 4];
        let i = [0.25; 4];
        let axis = AxisBlocks {
            a: 1.0,
            influence: &h,
            information: &i,
            var_floor: 1.0,
            robust: false,
            scale_dof: None,
        };
        assert!(scan(&[axis], &cfg()).is_none());
    }
}
