//! Messages to gated flight samples: the decoder, the gate and the rate
//! check, the one path that replay, calibration and the daemon share.
//! [`Ingest`] takes one message at a time (the daemon); [`read_log`] a
//! whole tlog (replay, calibration).

use crate::driver::Input;
use crate::gate::{Gate, GateConfig, Gated, Rejects};
use crate::mavlink::decode::{DecodeCounters, Decoder, DecoderConfig, Event, VehicleId};
use crate::mavlink::dialect::MavMessage;
use crate::mavlink::tlog::{TlogReader, TlogStats};
use crate::sample::AxisSample;
use serde::Serialize;
use std::io::{self, Read};

/// How logs become samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReaderConfig {
    /// Messages to samples.
    pub decoder: DecoderConfig,
    /// Which samples pass.
    pub gate: GateConfig,
    /// Below this IMU rate nothing is estimated, Hz.
    pub min_rate_hz: f64,
    /// Above this IMU rate nothing is estimated (a broken clock), Hz.
    pub max_rate_hz: f64,
}

/// One gated flight sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightSample {
    /// The caller's clock (log time in a replay), s.
    pub t_s: f64,
    /// The IMU's own clock, s since its first sample: the pipeline's time,
    /// so that a replay and a live link (at any speed) decide alike.
    pub sensor_s: f64,
    /// Measured IMU period, s.
    pub period_s: f64,
    /// Roll and pitch axes.
    pub axes: [AxisSample; 2],
    /// The data before is another segment.
    pub new_segment: bool,
    /// Samples missing just before this one (see [`crate::gate::Fill`]).
    pub fill: Option<crate::gate::Fill>,
}

impl FlightSample {
    /// The interpolated samples of a short hole before this one, then this
    /// one: what every consumer feeds on, so the grid stays uniform.
    pub fn with_fill(&self) -> impl Iterator<Item = FlightSample> + '_ {
        let n = self.fill.map_or(0, |f| f.missing);
        (1..=n)
            .map(move |k| {
                let f = self.fill.expect("n > 0 only with a fill");
                let w = f64::from(k) / f64::from(n + 1);
                let lerp = |a: &AxisSample, b: &AxisSample| AxisSample {
                    gyro: a.gyro + w * (b.gyro - a.gyro),
                    accel: a.accel + w * (b.accel - a.accel),
                    reference: a.reference + w * (b.reference - a.reference),
                };
                FlightSample {
                    sensor_s: self.sensor_s - f64::from(n + 1 - k) * self.period_s,
                    axes: [
                        lerp(&f.from[0], &self.axes[0]),
                        lerp(&f.from[1], &self.axes[1]),
                    ],
                    new_segment: false,
                    fill: None,
                    ..*self
                }
            })
            .chain(std::iter::once(FlightSample {
                fill: None,
                ..*self
            }))
    }
}

/// What one message meant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Ingested {
    /// A flight sample for the estimators.
    Sample(FlightSample),
    /// An IMU sample that is not for the estimators (ground, rejected, rate).
    Imu,
    /// The vehicle's heartbeat; `disarmed` when it just went from armed to disarmed.
    Heartbeat {
        /// Armed now.
        armed: bool,
        /// Just disarmed (a flight ended).
        disarmed: bool,
        /// Who sent it.
        vehicle: VehicleId,
    },
    /// Anything else.
    Other,
}

/// Messages to gated samples: decoder, gate and rate check, the one path
/// of replay, calibration and the daemon.
#[derive(Debug, Clone)]
pub struct Ingest {
    cfg: ReaderConfig,
    /// The decoder (its counters, the vehicle's id).
    pub decoder: Decoder,
    /// The gate (its counters, the measured rate).
    pub gate: Gate,
    /// Flight samples passed on.
    pub used: u64,
    /// In-flight samples not passed on because the rate is out of range.
    pub rate_out_of_range: u64,
    armed: bool,
    t0_us: Option<u64>,
}

impl Ingest {
    /// A fresh ingest.
    pub fn new(cfg: ReaderConfig) -> Self {
        Self {
            decoder: Decoder::new(cfg.decoder),
            gate: Gate::new(cfg.gate),
            cfg,
            used: 0,
            rate_out_of_range: 0,
            armed: false,
            t0_us: None,
        }
    }

    /// One message from `(system, component)` at the caller's time `t_s`.
    pub fn push(&mut self, t_s: f64, system: u8, component: u8, msg: &MavMessage) -> Ingested {
        match self.decoder.decode(system, component, msg) {
            Some(Event::Armed(a)) => {
                self.gate.set_armed(a);
                let disarmed = self.armed && !a;
                self.armed = a;
                match self.decoder.vehicle() {
                    Some(vehicle) => Ingested::Heartbeat {
                        armed: a,
                        disarmed,
                        vehicle,
                    },
                    None => Ingested::Other,
                }
            }
            Some(Event::Landed(l)) => {
                self.gate.set_landed(l);
                Ingested::Other
            }
            Some(Event::Reference { roll, pitch }) => {
                self.gate.set_reference(roll, pitch);
                Ingested::Other
            }
            Some(Event::Imu(s)) => {
                let t0 = *self.t0_us.get_or_insert(s.t_us);
                if s.t_us < t0 {
                    self.t0_us = Some(s.t_us);
                }
                let Gated::Sample {
                    axes,
                    new_segment,
                    fill,
                } = self.gate.push(&s)
                else {
                    return Ingested::Imu;
                };
                let (lo, hi) = (self.cfg.min_rate_hz, self.cfg.max_rate_hz);
                match self
                    .gate
                    .period_s()
                    .filter(|p| (lo..=hi).contains(&(1.0 / p)))
                {
                    Some(period_s) => {
                        self.used += 1;
                        Ingested::Sample(FlightSample {
                            t_s,
                            sensor_s: s.t_us.saturating_sub(self.t0_us.unwrap_or(s.t_us)) as f64
                                * 1e-6,
                            period_s,
                            axes,
                            new_segment,
                            fill,
                        })
                    }
                    None => {
                        self.rate_out_of_range += 1;
                        Ingested::Imu
                    }
                }
            }
            None => Ingested::Other,
        }
    }
}

/// What reading a log saw.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct LogStats {
    /// The tlog reader's counters.
    pub messages: TlogStats,
    /// What the decoder dropped.
    pub decode: DecodeCounters,
    /// What the gate rejected.
    pub rejects: Rejects,
    /// In-flight samples not used because the IMU rate is out of range.
    pub rate_out_of_range: u64,
    /// Samples passed on.
    pub used: u64,
    /// Measured IMU rate, Hz.
    pub imu_rate_hz: Option<f64>,
    /// Log time of the first and last record, us since the epoch.
    pub span_us: Option<(u64, u64)>,
}

/// Reads a tlog and calls `on_input` with what the estimator driver is
/// fed from it, as the daemon feeds it live: every gated flight sample
/// (short holes filled) and every disarm, at the record's time.
pub fn read_log<R: Read>(
    r: R,
    cfg: &ReaderConfig,
    mut on_input: impl FnMut(Input),
) -> io::Result<LogStats> {
    let mut reader = TlogReader::new(r);
    let mut ingest = Ingest::new(*cfg);
    let mut first = None;
    let mut last = 0;
    while let Some(rec) = reader.next_record()? {
        let t0 = *first.get_or_insert(rec.t_us);
        last = rec.t_us;
        let Some(msg) = rec.message else { continue };
        let t_s = rec.t_us.saturating_sub(t0) as f64 * 1e-6;
        match ingest.push(t_s, rec.system_id, rec.component_id, &msg) {
            Ingested::Sample(s) => s.with_fill().for_each(|s| on_input(Input::Sample(s))),
            Ingested::Heartbeat { disarmed: true, .. } => on_input(Input::Disarmed {
                unix_s: rec.t_us / 1_000_000,
            }),
            _ => {}
        }
    }
    Ok(LogStats {
        messages: reader.stats().clone(),
        decode: ingest.decoder.counters.clone(),
        rejects: ingest.gate.rejects,
        rate_out_of_range: ingest.rate_out_of_range,
        used: ingest.used,
        imu_rate_hz: ingest.gate.period_s().map(|p| 1.0 / p),
        span_us: first.map(|f| (f, last)),
    })
}
