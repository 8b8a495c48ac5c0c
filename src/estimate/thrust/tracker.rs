//! The thrust channel on flight samples: the gate, the blocks, the
//! learned curve, the track, the change test on `y` and the imbalance
//! test, in one streaming state machine. Per sample the work is the gate
//! and a few sums; per block (every `block_s`) the fit, the track and the
//! two scans over at most `ref_blocks + window_blocks` blocks.
//!
//! A block joins the fit and the noise estimates only once it is older
//! than the change test's window, so a change not yet decided teaches
//! nothing. A decided change in `y` at block `j` closes the regime: the
//! blocks before `j` end the old one, `j` and after start a new one, the
//! reference of the next test is the new regime's. The track stays
//! against the segment's first regime; the size of the last change is
//! refined as its regime grows (`since_change`). A new segment (a gap, a
//! landing) starts a new reference and keeps the learned slope, exponent
//! and noise.

use super::blocks::{Block, BlockBuilder};
use super::calibration::{MIN_BETA_SD, MIN_EXPONENT_SD, ThrustCalibration};
use super::config::ThrustConfig;
use super::contrast::ContrastNoise;
use super::curve_fit::{CLIMB_TAU_S, CurveFit, CurveParams, INFLOW_PRIOR_SD, Moments, Point};
use super::drift::{Clock, Drift, DriftLearner, STEP_SD};
use super::gate::{GateCounts, ThrustGate};
use super::imbalance::{ThrustLossEvidence, deviations, evidence, rms, scan_motors};
use super::noise::{BlockNoise, NoiseLearner};
use super::phase::{PhaseCounts, PhaseGate};
use super::shift::{Shift, ShiftScan, relocate};
use super::track::{block_ratio, level_ratio, ratio_of_log};
use crate::drag_law::MassEstimate;
use crate::error::Result;
use crate::estimate::fuse::Gaussian;
use crate::sample::{FlightSample, MAX_MOTORS};
use std::collections::VecDeque;

/// The prior of the blocks' noise of `y`: 2 % per block, AR(1) 0.3.
const Y_NOISE_PRIOR: BlockNoise = BlockNoise { sd: 0.02, rho: 0.3 };
/// Time constant of the slow mean of the specific force the climb rate
/// is taken about, s.
const F_REF_TAU_S: f64 = 60.0;
/// The prior of a motor's deviation noise.
const MOTOR_NOISE_PRIOR: BlockNoise = BlockNoise { sd: 0.02, rho: 0.3 };

/// `g` with `extra` more variance.
fn widened(g: Gaussian, extra: f64) -> Gaussian {
    Gaussian::new(g.mean, g.var + extra)
}

/// A change decided in `y`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustChange {
    /// Sensor time of the change (the start of its first block), s.
    pub at_s: f64,
    /// Its first block's index.
    pub block: u64,
    /// `ln(m_after / m_before)` at the decision, with its variance.
    pub log_change: Gaussian,
    /// The statistic and its threshold.
    pub stat: f64,
    /// The threshold.
    pub threshold: f64,
    /// With a calibration, the mass of the regime the change closed
    /// (its learned blocks, [`ThrustCalibration::log_mass`]).
    pub absolute_before: Option<MassEstimate>,
}

impl ThrustChange {
    /// The relative change `m_after / m_before - 1`, with its variance.
    pub fn relative(&self) -> Gaussian {
        let r = ratio_of_log(self.log_change);
        Gaussian::new(r.mean - 1.0, r.var)
    }
}

/// The scan of `y` at a block (decided or not).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChangeScan {
    /// The most likely shift.
    pub shift: Shift,
    /// The threshold it is decided at.
    pub threshold: f64,
}

/// What the thrust channel says at the end of a block.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustOutput {
    /// The block's means.
    pub block: Block,
    /// Its index in the flight.
    pub index: u64,
    /// `y` of the block (log mass up to a constant).
    pub y: f64,
    /// The learned slope and voltage exponent.
    pub params: CurveParams,
    /// The blocks' noise of `y`.
    pub noise: BlockNoise,
    /// The block's mass against the segment's start, `m / m_ref`, with its variance.
    pub relative_mass: Option<Gaussian>,
    /// The current regime's level against the segment's start.
    pub level_mass: Option<Gaussian>,
    /// With a calibration, the current regime's level as a mass.
    pub absolute_mass: Option<MassEstimate>,
    /// The scan of `y`.
    pub scan: Option<ChangeScan>,
    /// A change decided at this block.
    pub change: Option<ThrustChange>,
    /// The last decided change's size, `ln(m_now / m_before)`, refined as
    /// its regime grows.
    pub since_change: Option<Gaussian>,
    /// The motors' imbalance (rms of the log shares about their mean).
    pub imbalance_rms: Option<f64>,
    /// The scan of the motors' shares.
    pub imbalance: Option<ThrustLossEvidence>,
    /// An imbalance change decided at this block, or within the change
    /// test's window before the change in `y` decided at this block (one
    /// event: the phase gate and the smallest change worth deciding can
    /// put the `y` decision a few blocks after the motors'; `imbalance` is
    /// then that change's evidence refined since).
    pub imbalance_change: bool,
    /// The level's slow part learned so far ([`super::drift`]), which the
    /// track's sd (`relative_mass`, `level_mass`) carries.
    pub drift: Drift,
    /// The last decided imbalance change, refined as its regime grows:
    /// each motor's mean share since against before, the motor that moved
    /// most (its loss and the step in `y` it explains, to set beside
    /// `since_change`).
    pub imbalance_since: Option<ThrustLossEvidence>,
}

/// One block as the scans keep it.
#[derive(Debug, Clone, Copy)]
struct Entry {
    index: u64,
    end_s: f64,
    point: Point,
    dev: Option<[f64; MAX_MOTORS]>,
    motors: usize,
}

/// The thrust channel's state (module docs).
#[derive(Debug, Clone)]
pub struct ThrustTracker {
    cfg: ThrustConfig,
    scan: ShiftScan,
    y_threshold: f64,
    calibration: Option<ThrustCalibration>,
    gate: ThrustGate,
    phase: PhaseGate,
    builder: BlockBuilder,
    fit: CurveFit,
    y_noise: NoiseLearner,
    motor_noise: Vec<NoiseLearner>,
    recent: VecDeque<Entry>,
    next_index: u64,
    next_learn: u64,
    y_start: u64,
    imb_start: u64,
    imb_before: Option<([f64; MAX_MOTORS], usize)>,
    imb_decided: Option<u64>,
    reference: Option<Moments>,
    before_change: Option<Moments>,
    last_ln_v: f64,
    /// A battery voltage has been seen since the tracker started (until
    /// then the change test decides only steps beyond
    /// `min_change_without_voltage`).
    has_voltage: bool,
    last_learned: Option<Entry>,
    climb: f64,
    f_ref: Option<f64>,
    contrast: ContrastNoise,
    learned: VecDeque<Point>,
    /// The level's slow part ([`super::drift`]): its learner, the learned
    /// blocks of the last long lag (time, point), the current regime's
    /// and the reference's block times.
    drift: DriftLearner,
    lagged: VecDeque<(f64, Point)>,
    clock: Clock,
    ref_clock: Option<Clock>,
    /// Every block learned this flight, whatever its regime: a
    /// calibration flight keeps one mass, so a change decided on it was
    /// false and its blocks still count.
    flight: Moments,
}

impl ThrustTracker {
    /// A tracker with the settings `cfg` (validated).
    pub fn new(cfg: ThrustConfig) -> Result<Self> {
        cfg.validate()?;
        let scan = ShiftScan::of(&cfg);
        let beta = Gaussian::new(1.0, cfg.beta_prior_sd.powi(2));
        let p = Gaussian::new(cfg.curve.voltage_exponent, cfg.exponent_prior_sd.powi(2));
        Ok(Self {
            y_threshold: scan.threshold(cfg.false_alarms_per_hour, cfg.block_s, 1),
            scan,
            calibration: None,
            gate: ThrustGate::new(cfg),
            phase: PhaseGate::new(cfg.phase, cfg.block_s),
            builder: BlockBuilder::new(cfg.block_s, cfg.min_block_share),
            fit: CurveFit::new(beta, p),
            y_noise: NoiseLearner::new(Y_NOISE_PRIOR, cfg.sd_floor),
            motor_noise: vec![NoiseLearner::new(MOTOR_NOISE_PRIOR, cfg.sd_floor); MAX_MOTORS],
            recent: VecDeque::with_capacity(cfg.ref_blocks + cfg.window_blocks + 1),
            next_index: 0,
            next_learn: 0,
            y_start: 0,
            imb_start: 0,
            imb_before: None,
            imb_decided: None,
            reference: None,
            before_change: None,
            last_ln_v: 0.0,
            has_voltage: false,
            last_learned: None,
            climb: 0.0,
            f_ref: None,
            contrast: ContrastNoise::new(&scan),
            learned: VecDeque::with_capacity(cfg.ref_blocks + cfg.window_blocks + 1),
            flight: Moments::default(),
            drift: DriftLearner::default(),
            lagged: VecDeque::new(),
            clock: Clock::default(),
            ref_clock: None,
            cfg,
        })
    }

    /// A tracker that reads the command with a calibration's curve, starts
    /// from its slope and exponent, and states absolute masses.
    pub fn with_calibration(cfg: ThrustConfig, cal: ThrustCalibration) -> Result<Self> {
        let cfg = ThrustConfig {
            curve: cal.curve,
            ..cfg
        };
        let mut t = Self::new(cfg)?;
        let p = &cal.params;
        t.fit = CurveFit::new(
            Gaussian::new(p.beta, p.var[0].max(MIN_BETA_SD.powi(2))),
            Gaussian::new(p.exponent, p.var[1].max(MIN_EXPONENT_SD.powi(2))),
        )
        .with_inflow_prior(Gaussian::new(
            p.inflow,
            p.var[2].max(INFLOW_PRIOR_SD.powi(2) / 4.0),
        ));
        t.calibration = Some(cal);
        Ok(t)
    }

    /// The gate's counts.
    pub fn gate_counts(&self) -> GateCounts {
        self.gate.counts()
    }

    /// The flight-phase gate's counts of blocks.
    pub fn phase_counts(&self) -> PhaseCounts {
        self.phase.counts()
    }

    /// The threshold of the change test on `y`.
    pub fn threshold(&self) -> f64 {
        self.y_threshold
    }

    /// The learned slope and exponent now.
    pub fn params(&self) -> CurveParams {
        self.fit.params(&self.y_noise.noise())
    }

    /// This flight as a calibration at `mass_kg`: the mean point of every
    /// block it learned and of the window's blocks not yet learned, under
    /// the parameters learned now.
    pub fn calibration(&self, mass_kg: f64) -> Result<ThrustCalibration> {
        let noise = self.y_noise.noise();
        let mut m = self.flight;
        for e in self.recent.iter().filter(|e| e.index >= self.next_learn) {
            m.add(e.point);
        }
        ThrustCalibration::new(
            self.cfg.curve,
            &self.fit.params(&noise),
            &m.mean(),
            noise.var_of_mean(m.count()),
            mass_kg,
            m.count(),
        )
    }

    /// With a calibration, the mass of a regime with moments `level`.
    fn absolute(
        &self,
        params: &CurveParams,
        noise: &BlockNoise,
        level: &Moments,
    ) -> Option<MassEstimate> {
        let cal = self.calibration.as_ref().filter(|_| level.count() > 0)?;
        let g = cal.log_mass(params, &level.mean(), noise.var_of_mean(level.count()));
        let m = g.mean.exp();
        Some(MassEstimate {
            mass: m,
            var: m * m * g.var,
        })
    }

    /// Takes one flight sample; returns the thrust channel's output when
    /// it closes a block.
    pub fn push(&mut self, s: &FlightSample) -> Option<ThrustOutput> {
        let gated = self.gate.check(s);
        if !s.sensor_s.is_finite() {
            return None;
        }
        let mut out = None;
        if s.new_segment {
            out = self.builder.flush().and_then(|b| self.on_block(b));
            self.new_segment();
        }
        if let Some(b) = self.builder.push(s.sensor_s, gated.as_ref().ok()) {
            out = self.on_block(b).or(out);
        }
        out
    }

    fn new_segment(&mut self) {
        self.learn_until(u64::MAX);
        self.fit.new_regime();
        self.recent.clear();
        self.y_start = self.next_index;
        self.imb_start = self.next_index;
        self.imb_before = None;
        self.imb_decided = None;
        self.reference = None;
        self.before_change = None;
        self.last_learned = None;
        self.climb = 0.0;
        self.f_ref = None;
        self.learned.clear();
        self.lagged.clear();
        self.clock = Clock::default();
        self.ref_clock = None;
        self.phase.new_segment();
        self.motor_noise.iter_mut().for_each(NoiseLearner::restart);
    }

    /// The block's point; the climb rate is the autopilot's where the
    /// block has one, else a leaky integral of the specific force about
    /// its slow mean ([`super::curve_fit`]).
    fn point_of(&mut self, b: &Block) -> Point {
        if let Some(v) = b.voltage_v {
            self.last_ln_v = (v / self.cfg.curve.voltage_ref_v).ln();
            self.has_voltage = true;
        }
        let dt = self.cfg.block_s;
        let f = b.specific_force;
        let f_ref = *self.f_ref.get_or_insert(f);
        self.climb = self.climb * (-dt / CLIMB_TAU_S).exp() + (f - f_ref) * dt;
        self.f_ref = Some(f_ref + (f - f_ref) * dt / F_REF_TAU_S);
        Point {
            x1: b.share.ln(),
            x2: self.last_ln_v,
            x3: b.climb_m_s.unwrap_or(self.climb),
            z: f.ln(),
        }
    }

    fn on_block(&mut self, b: Block) -> Option<ThrustOutput> {
        let point = self.point_of(&b);
        if !self.phase.accept(&b) {
            return None;
        }
        if !(point.x1.is_finite() && point.x2.is_finite() && point.z.is_finite()) {
            return None;
        }
        let n = b.motor_count.min(MAX_MOTORS);
        let dev = if b.per_motor {
            deviations(&b.motor_shares[..n])
        } else {
            None
        };
        let index = self.next_index;
        self.next_index += 1;
        let step = self.recent.back().map_or(0.0, |l| point.x1 - l.point.x1);
        self.recent.push_back(Entry {
            index,
            end_s: b.end_s,
            point,
            dev,
            motors: n,
        });
        while self.recent.len() > self.cfg.ref_blocks + self.cfg.window_blocks {
            self.recent.pop_front();
        }
        self.learn_until((index + 1).saturating_sub(self.cfg.window_blocks as u64));

        let noise = self.y_noise.noise();
        let params = self.fit.params(&noise);
        let (scan, change) = self.scan_y(&params);
        let imbalance = self.scan_imbalance(n);
        let imbalance_change = imbalance.is_some_and(|e| e.decided());
        if let Some(e) = imbalance.filter(|e| e.decided()) {
            let j = index + 1 - e.after as u64;
            let from = j
                .saturating_sub(self.cfg.ref_blocks as u64)
                .max(self.imb_start);
            self.imb_before = self.mean_deviations(from, j, n);
            self.imb_start = j;
            self.motor_noise.iter_mut().for_each(NoiseLearner::restart);
        }
        let imbalance_since = self.imbalance_since(n);
        if imbalance_change {
            self.imb_decided = Some(index);
        }
        // the motors' change explains at least half of the step in y, with its sign
        let explains = |e: &ThrustLossEvidence, c: &ThrustChange| {
            let d = c.log_change.mean;
            e.explained_log_change * d > 0.0 && e.explained_log_change.abs() >= 0.5 * d.abs()
        };
        let joint = !imbalance_change
            && self
                .imb_decided
                .is_some_and(|k| index - k <= self.cfg.window_blocks as u64)
            && change
                .zip(imbalance_since)
                .is_some_and(|(c, e)| explains(&e, &c));
        let (imbalance, imbalance_change) = if joint {
            (imbalance_since.or(imbalance), true)
        } else {
            (imbalance, imbalance_change)
        };
        let level = self.level();
        let reference = self.reference.unwrap_or(*self.fit.current());
        let has_ref = reference.count() > 0;
        let (block_drift, level_drift) = self.drift_vars(b.end_s);
        let block_drift = block_drift + (STEP_SD * step).powi(2);
        let relative_mass = has_ref.then(|| {
            ratio_of_log(widened(
                block_ratio(&params, &noise, &point, &reference),
                block_drift,
            ))
        });
        let level_mass = (has_ref && level.count() > 0).then(|| {
            ratio_of_log(widened(
                level_ratio(&params, &noise, &level, &reference),
                level_drift,
            ))
        });
        let since_change = self
            .before_change
            .filter(|_| level.count() > 0)
            .map(|before| level_ratio(&params, &noise, &level, &before));
        let absolute_mass = self.absolute(&params, &noise, &level);
        Some(ThrustOutput {
            block: b,
            index,
            y: params.y(&point),
            params,
            noise,
            relative_mass,
            level_mass,
            absolute_mass,
            scan,
            change,
            since_change,
            imbalance_rms: dev.map(|d| rms(&d, n)),
            imbalance,
            imbalance_change,
            drift: self.drift.drift(),
            imbalance_since,
        })
    }

    /// The current regime's level: its learned moments and the blocks of
    /// the window not yet learned.
    fn level(&self) -> Moments {
        let mut m = *self.fit.current();
        for e in self
            .recent
            .iter()
            .filter(|e| e.index >= self.next_learn.max(self.y_start))
        {
            m.add(e.point);
        }
        m
    }

    /// The slow part's variance of a block ending at `t` and of the
    /// current level against the track's reference ([`super::drift`]).
    fn drift_vars(&self, t: f64) -> (f64, f64) {
        let d = self.drift.drift();
        let (reference, grown) = match self.ref_clock {
            Some(c) => (c, false),
            None => (self.clock, true),
        };
        let mut level = self.clock;
        let from = self.next_learn.max(self.y_start);
        for e in self.recent.iter().filter(|e| e.index >= from) {
            level.add(e.end_s);
        }
        (
            d.slow_var + d.walk * reference.walk_to(t),
            d.walk * reference.walk_of(&level, grown),
        )
    }

    /// Takes a learned block into the slow part's pairs and clock.
    fn learn_drift(&mut self, params: &CurveParams, noise: &BlockNoise, t: f64, p: &Point) {
        self.clock.add(t);
        let tol = 0.25 * self.cfg.block_s;
        for (lag, l) in DriftLearner::LAGS.iter().enumerate() {
            let want = t - l;
            let k = self.lagged.partition_point(|(s, _)| *s < want - tol);
            if let Some((s, old)) = self.lagged.get(k).filter(|(s, _)| (s - want).abs() <= tol) {
                debug_assert!(*s < t);
                let d = params.y(p) - params.y(old);
                self.drift.push(lag, d, noise, self.cfg.block_s);
            }
        }
        self.lagged.push_back((t, *p));
        let oldest = t - DriftLearner::LAGS[1] - tol;
        while self.lagged.front().is_some_and(|(s, _)| *s < oldest) {
            self.lagged.pop_front();
        }
    }

    /// Learns the blocks before index `end` not yet learned.
    fn learn_until(&mut self, end: u64) {
        let noise = self.y_noise.noise();
        let white = self.y_noise.white();
        let params = self.fit.params(&noise);
        let from = self.next_learn;
        let fresh: Vec<Entry> = self
            .recent
            .iter()
            .filter(|e| e.index >= from && e.index < end)
            .copied()
            .collect();
        for e in &fresh {
            self.learn_drift(&params, &noise, e.end_s, &e.point);
            // the difference of two blocks with the same parameters: a
            // level recomputed with a moving slope would add its drift
            let d = self
                .last_learned
                .filter(|l| l.index + 1 == e.index)
                .map(|l| params.y(&e.point) - params.y(&l.point));
            if d.is_none() {
                self.fit.break_chain();
            }
            self.fit.add(e.point);
            self.flight.add(e.point);
            self.learned.push_back(e.point);
            if self.learned.len() > self.cfg.ref_blocks + self.cfg.window_blocks {
                self.learned.pop_front();
            }
            let ys: Vec<f64> = self.learned.iter().map(|p| params.y(p)).collect();
            self.contrast
                .push(&ys, |a, b| white.var_of_mean(a) + white.var_of_mean(b));
            self.y_noise.push_difference(d);
            self.last_learned = Some(*e);
            if let Some(d) = e.dev {
                for (l, v) in self.motor_noise.iter_mut().zip(&d[..e.motors]) {
                    l.push(*v);
                }
            }
        }
        self.next_learn = self.next_learn.max(end.min(self.next_index));
    }

    /// The change test on `y` (its variance: [`super::contrast`]); a
    /// decided change closes the regime.
    fn scan_y(&mut self, params: &CurveParams) -> (Option<ChangeScan>, Option<ThrustChange>) {
        let y: Vec<f64> = self
            .recent
            .iter()
            .filter(|e| e.index >= self.y_start)
            .map(|e| params.y(&e.point))
            .collect();
        let (contrast, white) = (&self.contrast, self.y_noise.white());
        let var = |a, b| (white.var_of_mean(a) + white.var_of_mean(b)) * contrast.scale(a);
        let scan = if self.has_voltage {
            self.scan
        } else {
            ShiftScan {
                min_change: self.cfg.min_change_without_voltage,
                ..self.scan
            }
        };
        let Some(shift) = scan.scan_with(&y, var) else {
            return (None, None);
        };
        let scan = ChangeScan {
            shift,
            threshold: self.y_threshold,
        };
        if shift.stat <= self.y_threshold {
            return (Some(scan), None);
        }
        let shift = relocate(&y, shift, self.cfg.ref_blocks, var);
        let j = self.next_index - shift.after as u64;
        let at_s = self
            .recent
            .iter()
            .find(|e| e.index == j)
            .map_or(f64::NAN, |e| e.end_s - self.cfg.block_s);
        // close the old regime at j
        self.learn_until(j);
        let old = *self.fit.current();
        let absolute_before = self.absolute(params, &self.y_noise.noise(), &old);
        if self.reference.is_none() {
            self.reference = Some(old);
            self.ref_clock = Some(self.clock);
        }
        self.clock = Clock::default();
        self.lagged.clear();
        self.before_change = Some(old);
        self.fit.new_regime();
        self.y_start = j;
        self.next_learn = j;
        self.last_learned = None;
        self.learned.clear();
        let change = ThrustChange {
            at_s,
            block: j,
            log_change: shift.delta,
            stat: shift.stat,
            threshold: self.y_threshold,
            absolute_before,
        };
        (Some(scan), Some(change))
    }

    /// Each motor's mean deviation over the blocks `from..to` of `n`
    /// motors, and how many blocks.
    fn mean_deviations(&self, from: u64, to: u64, n: usize) -> Option<([f64; MAX_MOTORS], usize)> {
        let mut sum = [0.0; MAX_MOTORS];
        let mut count = 0usize;
        let blocks = self
            .recent
            .iter()
            .filter(|e| e.index >= from && e.index < to && e.motors == n);
        for d in blocks.filter_map(|e| e.dev) {
            sum.iter_mut().zip(&d).for_each(|(s, v)| *s += v);
            count += 1;
        }
        (count > 0).then(|| (sum.map(|s| s / count as f64), count))
    }

    fn imbalance_since(&self, n: usize) -> Option<ThrustLossEvidence> {
        let (before, nb) = self.imb_before?;
        let (after, na) = self.mean_deviations(self.imb_start, self.next_index, n)?;
        let motor = (0..n.min(MAX_MOTORS)).max_by(|&a, &b| {
            (after[a] - before[a])
                .abs()
                .total_cmp(&(after[b] - before[b]).abs())
        })?;
        let noise = self.motor_noise[motor].noise();
        let d = after[motor] - before[motor];
        let var = noise.var_of_mean(na) + noise.var_of_mean(nb);
        let shift = Shift {
            after: na,
            before: nb,
            delta: Gaussian::new(d, var),
            stat: d * d / var,
        };
        let threshold = ShiftScan::plain(&self.cfg).threshold(
            self.cfg.false_alarms_per_hour,
            self.cfg.block_s,
            n,
        );
        Some(evidence(motor, n, &shift, threshold))
    }

    fn scan_imbalance(&self, n: usize) -> Option<ThrustLossEvidence> {
        let entries: Vec<&Entry> = self
            .recent
            .iter()
            .rev()
            .take_while(|e| e.index >= self.imb_start && e.dev.is_some() && e.motors == n)
            .collect();
        if entries.is_empty() || n < 2 {
            return None;
        }
        let series: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                entries
                    .iter()
                    .rev()
                    .filter_map(|e| e.dev.map(|d| d[i]))
                    .collect()
            })
            .collect();
        let noise: Vec<BlockNoise> = self.motor_noise[..n]
            .iter()
            .map(NoiseLearner::noise)
            .collect();
        let motors = ShiftScan::motors(&self.cfg);
        let threshold = motors.threshold(self.cfg.false_alarms_per_hour, self.cfg.block_s, n);
        scan_motors(&motors, &series, &noise, threshold)
    }
}
