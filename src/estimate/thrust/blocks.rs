//! Block means of the gated vertical samples, at any IMU rate.
//!
//! A block is a bin of `block_s` seconds of sensor time
//! (`k = floor(t / block_s)`), so 0.5 s holds 10 samples at 20 Hz and 500
//! at 1000 Hz alike. Per block:
//!
//! ```text
//! f_z  = mean over accepted samples of the specific force
//! cbar = mean over accepted samples of mean_i c(x_i)
//! c_i  = mean over accepted samples of c(x_i)          (each motor)
//! lnV  = ln(mean V / V_ref)                            (where streamed)
//! w    = mean climb rate                               (where streamed in at least half the samples)
//! a_h  = |(mean a_roll, mean a_pitch)|                 (the lateral specific force: rotor drag)
//! ```
//!
//! Means first, logs after: a mean removes vibration, a log of a noisy
//! sample would bias. A block counts when at least `min_block_share` of
//! the samples that fell in it were accepted, so a block is not the mean
//! of a few samples that passed a gate its neighbours failed.

use super::gate::GatedVertical;
use crate::sample::MAX_MOTORS;

/// One block's means.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Block {
    /// Sensor time of the block's end, s.
    pub end_s: f64,
    /// Mean specific force, m/s^2.
    pub specific_force: f64,
    /// Mean thrust fraction over the motors (assumed curve).
    pub share: f64,
    /// Mean thrust fraction of each motor (first `motor_count`).
    pub motor_shares: [f64; MAX_MOTORS],
    /// Motors.
    pub motor_count: usize,
    /// Per-motor outputs throughout the block.
    pub per_motor: bool,
    /// Mean voltage, V, where streamed.
    pub voltage_v: Option<f64>,
    /// Mean measured climb rate, m/s, where streamed in at least half the
    /// accepted samples.
    pub climb_m_s: Option<f64>,
    /// Magnitude of the mean lateral specific force, m/s^2 (the rotors'
    /// drag: the airspeed).
    pub lateral_accel: f64,
    /// Samples accepted.
    pub samples: usize,
    /// Samples that fell in the block, accepted or not.
    pub seen: usize,
}

/// The running sums of the block being filled.
#[derive(Debug, Clone)]
pub struct BlockBuilder {
    block_s: f64,
    min_share: f64,
    bin: Option<i64>,
    seen: usize,
    n: usize,
    f: f64,
    share: f64,
    motors: [f64; MAX_MOTORS],
    motor_count: usize,
    per_motor: bool,
    v: f64,
    n_v: usize,
    w: f64,
    n_w: usize,
    lateral: [f64; 2],
    void: bool,
}

impl BlockBuilder {
    /// An empty builder of blocks of `block_s` seconds.
    pub fn new(block_s: f64, min_share: f64) -> Self {
        Self {
            block_s,
            min_share,
            bin: None,
            seen: 0,
            n: 0,
            f: 0.0,
            share: 0.0,
            motors: [0.0; MAX_MOTORS],
            motor_count: 0,
            per_motor: true,
            v: 0.0,
            n_v: 0,
            w: 0.0,
            n_w: 0,
            lateral: [0.0; 2],
            void: false,
        }
    }

    /// Takes one sample at sensor time `t_s` (finite), accepted or not;
    /// returns the block it closed, if that block counts.
    pub fn push(&mut self, t_s: f64, sample: Option<&GatedVertical>) -> Option<Block> {
        let bin = (t_s / self.block_s).floor() as i64;
        let closed = match self.bin {
            Some(b) if b != bin => self.finish(),
            _ => None,
        };
        self.bin = Some(bin);
        self.seen += 1;
        if let Some(s) = sample {
            if self.n > 0 && s.motor_count != self.motor_count {
                // a different motor set inside a block: the block is void
                self.void = true;
            } else {
                self.add(s);
            }
        }
        closed
    }

    /// Closes the block being filled (a segment ended); returns it if it counts.
    pub fn flush(&mut self) -> Option<Block> {
        let b = self.finish();
        self.bin = None;
        b
    }

    fn add(&mut self, s: &GatedVertical) {
        self.n += 1;
        self.f += s.specific_force;
        self.share += s.mean_share();
        self.motor_count = s.motor_count;
        self.per_motor &= s.per_motor;
        for (m, x) in self.motors.iter_mut().zip(&s.shares[..s.motor_count]) {
            *m += x;
        }
        if let Some(v) = s.voltage_v {
            self.v += v;
            self.n_v += 1;
        }
        if let Some(w) = s.climb_m_s {
            self.w += w;
            self.n_w += 1;
        }
        for (l, a) in self.lateral.iter_mut().zip(&s.lateral) {
            *l += a;
        }
    }

    fn finish(&mut self) -> Option<Block> {
        let (n, seen) = (self.n, self.seen);
        let end = self.bin.map(|b| (b + 1) as f64 * self.block_s);
        let out = (!self.void && n > 0 && n as f64 >= self.min_share * seen as f64)
            .then(|| {
                let nf = n as f64;
                let mut motor_shares = [0.0; MAX_MOTORS];
                for (o, m) in motor_shares.iter_mut().zip(&self.motors) {
                    *o = m / nf;
                }
                Block {
                    end_s: end.unwrap_or(0.0),
                    specific_force: self.f / nf,
                    share: self.share / nf,
                    motor_shares,
                    motor_count: self.motor_count,
                    per_motor: self.per_motor,
                    voltage_v: (self.n_v > 0).then(|| self.v / self.n_v as f64),
                    climb_m_s: (2 * self.n_w >= n).then(|| self.w / self.n_w as f64),
                    lateral_accel: (self.lateral[0] / nf).hypot(self.lateral[1] / nf),
                    samples: n,
                    seen,
                }
            })
            .filter(|b| b.specific_force.is_finite() && b.share > 0.0);
        *self = Self::new(self.block_s, self.min_share);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gated(f: f64, share: f64) -> GatedVertical {
        GatedVertical {
            specific_force: f,
            shares: [share; MAX_MOTORS],
            motor_count: 4,
            per_motor: true,
            voltage_v: Some(16.0),
            climb_m_s: None,
            lateral: [0.0; 2],
        }
    }

    #[test]
    fn blocks_are_bins_of_sensor_time_at_any_rate() {
        for rate in [20.0, 200.0, 1000.0] {
            // GIVEN 2 s of samples at `rate`
            let mut b = BlockBuilder::new(0.5, 0.5);
            let n = (2.0 * rate) as usize;
            let mut closed: Vec<Block> = (0..n)
                .filter_map(|k| {
                    let t = k as f64 / rate;
                    b.push(t, Some(&gated(9.0 + t, 0.3)))
                })
                .collect();
            closed.extend(b.flush());
            // THEN four blocks of means, each of rate / 2 samples
            assert_eq!(closed.len(), 4, "{rate}");
            assert_eq!(closed[0].samples, (rate / 2.0) as usize);
            assert!((closed[0].share - 0.3).abs() < 1e-12);
            assert!((closed[3].end_s - 2.0).abs() < 1e-12);
            let mean_t = 0.75 - 0.5 / rate;
            assert!((closed[1].specific_force - (9.0 + mean_t)).abs() < 1e-9);
        }
    }

    #[test]
    fn a_block_mostly_rejected_does_not_count() {
        let mut b = BlockBuilder::new(0.5, 0.5);
        for k in 0..10 {
            let s = gated(9.8, 0.3);
            b.push(k as f64 * 0.05, (k < 3).then_some(&s));
        }
        assert_eq!(b.flush(), None);
    }
}
