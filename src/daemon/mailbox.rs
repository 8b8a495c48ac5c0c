//! The estimator thread's mailbox: batches of samples and control inputs
//! in one order. Pushing never blocks. When the samples waiting exceed the
//! capacity the oldest samples are dropped, each counted as one drop, and
//! the first sample after the hole starts a new segment (the estimators
//! never bridge it). Control inputs (disarm, calibration start or cancel,
//! stop) are never dropped: a calibration flight announced under load is
//! still captured.

use crate::sample::{Control, FlightSample};
use std::collections::VecDeque;
use std::sync::{Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// One flight sample and when it arrived (for the alert delay).
pub type Timed = (FlightSample, Instant);

/// What the estimator thread is given.
#[derive(Debug, Clone)]
pub enum Work {
    /// Flight samples in time order.
    Samples(Vec<Timed>),
    /// A control input (never a sample: the type keeps one out).
    Control(Control),
    /// End the thread.
    Stop,
}

#[derive(Debug, Default)]
struct Queue {
    items: VecDeque<Work>,
    samples: usize,
    dropped: u64,
}

/// A bounded mailbox that drops samples only.
#[derive(Debug)]
pub struct Mailbox {
    queue: Mutex<Queue>,
    ready: Condvar,
    capacity: usize,
}

impl Mailbox {
    /// A mailbox holding at most `capacity` samples (at least 1) and any
    /// number of control inputs.
    pub fn new(capacity: usize) -> Self {
        Self {
            queue: Mutex::new(Queue::default()),
            ready: Condvar::new(),
            capacity: capacity.max(1),
        }
    }

    fn lock(&self) -> MutexGuard<'_, Queue> {
        self.queue.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Adds a batch of samples, dropping the oldest samples waiting when
    /// the mailbox is over capacity.
    pub fn push_samples(&self, batch: Vec<Timed>) {
        if batch.is_empty() {
            return;
        }
        let mut q = self.lock();
        q.samples += batch.len();
        q.items.push_back(Work::Samples(batch));
        let excess = q.samples.saturating_sub(self.capacity);
        if excess > 0 {
            drop_oldest(&mut q, excess);
        }
        drop(q);
        self.ready.notify_one();
    }

    /// Adds a control input (never dropped).
    pub fn push_control(&self, control: Control) {
        self.push(Work::Control(control));
    }

    /// Asks the thread to end (after what is queued).
    pub fn stop(&self) {
        self.push(Work::Stop);
    }

    fn push(&self, w: Work) {
        self.lock().items.push_back(w);
        self.ready.notify_one();
    }

    /// The oldest item, waiting at most `timeout`.
    pub fn pop(&self, timeout: Duration) -> Option<Work> {
        let q = self.lock();
        let (mut q, _) = self
            .ready
            .wait_timeout_while(q, timeout, |q| q.items.is_empty())
            .unwrap_or_else(|p| p.into_inner());
        let w = q.items.pop_front();
        if let Some(Work::Samples(b)) = &w {
            q.samples -= b.len();
        }
        w
    }

    /// Samples dropped so far.
    pub fn dropped(&self) -> u64 {
        self.lock().dropped
    }
}

/// Drops `n` samples from the oldest batches and marks the hole.
fn drop_oldest(q: &mut Queue, mut n: usize) {
    let mut i = 0;
    while n > 0 && i < q.items.len() {
        let Work::Samples(b) = &mut q.items[i] else {
            i += 1;
            continue;
        };
        let k = n.min(b.len());
        b.drain(..k);
        n -= k;
        q.samples -= k;
        q.dropped += k as u64;
        if b.is_empty() {
            q.items.remove(i);
        } else {
            i += 1;
        }
    }
    // the data after the hole is another segment
    if let Some(first) = q.items.iter_mut().find_map(|w| match w {
        Work::Samples(b) => b.first_mut(),
        _ => None,
    }) {
        first.0.new_segment = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sample::AxisSample;

    fn sample(k: usize) -> Timed {
        let a = AxisSample {
            gyro: k as f64,
            accel: 0.0,
            reference: 0.0,
        };
        let s = FlightSample {
            t_s: k as f64,
            sensor_s: k as f64,
            period_s: 1.0,
            axes: [a, a],
            new_segment: false,
            fill: None,
            vertical: None,
        };
        (s, Instant::now())
    }

    fn batch(r: std::ops::Range<usize>) -> Vec<Timed> {
        r.map(sample).collect()
    }

    /// GIVEN a full mailbox WHEN more samples come THEN the oldest samples
    /// go, one count each, the hole starts a segment, and every control
    /// input stays, in order.
    #[test]
    fn drops_samples_never_control() {
        let m = Mailbox::new(10);
        m.push_control(Control::CalibrationStart {
            mass_kg: 0.5,
            until_disarmed: true,
        });
        m.push_samples(batch(0..8));
        m.push_control(Control::Disarmed { unix_s: 1 });
        m.push_samples(batch(8..20));
        assert_eq!(m.dropped(), 10);
        let mut got = Vec::new();
        while let Some(w) = m.pop(Duration::ZERO) {
            got.push(w);
        }
        assert!(matches!(
            got[0],
            Work::Control(Control::CalibrationStart { .. })
        ));
        assert!(matches!(got[1], Work::Control(Control::Disarmed { .. })));
        let Work::Samples(b) = &got[2] else {
            panic!("{got:?}")
        };
        let ks: Vec<f64> = b.iter().map(|s| s.0.sensor_s).collect();
        assert_eq!(ks, (10..20).map(|k| k as f64).collect::<Vec<_>>());
        assert!(b[0].0.new_segment && !b[1].0.new_segment);
        assert_eq!(got.len(), 3);
        assert!(m.pop(Duration::from_millis(1)).is_none());
    }
}
