//! Messages to gated flight samples: the decoder, the gate and the rate
//! check, the one path that replay, calibration and the daemon share.
//! [`Ingest`] takes one message at a time (the daemon); [`read_log`] a
//! whole log (replay, calibration): a tlog, a PX4 ULog or an ArduPilot
//! DataFlash log, told apart by content, each format's records mapped by
//! its decoder onto the same events, which then take the one path.

use crate::gate::{Gate, GateConfig, Gated, Rejects};
use crate::logs::tlog::TlogReader;
use crate::logs::{LogFormat, RecordStats, SNIFF_BYTES, dataflash, ulog};
use crate::mavlink::decode::{DecodeCounters, Decoder, DecoderConfig, Event, VehicleId};
use crate::mavlink::decode_thrust::thrust_event;
use crate::mavlink::dialect::MavMessage;
use crate::sample::{Control, FlightSample, Input};
use crate::vertical_hold::{VerticalHold, VerticalStats};
use serde::Serialize;
use std::collections::BTreeMap;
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
    /// The part of a log replayed (`replay --from --to`); None: all of it
    /// (always, live).
    pub range: Option<LogRange>,
}

/// A part of a log, in log time (`t_s`): the IMU samples outside it are
/// dropped before the gate, as if the log had been cut there. The
/// vehicle's state (armed, landed, the latest pilot reference) is still
/// followed from the start, as the autopilot knew it at the cut.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LogRange {
    /// From, s (inclusive).
    pub from_s: f64,
    /// To, s (exclusive); None: to the end.
    pub to_s: Option<f64>,
}

impl LogRange {
    /// Whether log time `t_s` is in the range.
    pub fn contains(&self, t_s: f64) -> bool {
        t_s >= self.from_s && self.to_s.is_none_or(|to| t_s < to)
    }
}

/// What one message meant.
// Nearly every message that means something is a sample: boxing it would
// allocate per sample to shrink the rare variants.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Ingested {
    /// A flight sample for the estimators.
    Sample(FlightSample),
    /// An IMU sample that is not for the estimators (ground, rejected, rate).
    Imu,
    /// The armed state from an onboard log (no heartbeat, no vehicle id).
    Armed {
        /// Armed now.
        armed: bool,
        /// Just disarmed (a flight ended).
        disarmed: bool,
    },
    /// The vehicle's heartbeat; `disarmed` when it just went from armed to disarmed.
    Heartbeat {
        /// Armed now.
        armed: bool,
        /// Just disarmed (a flight ended).
        disarmed: bool,
        /// Who sent it.
        vehicle: VehicleId,
    },
    /// The vehicle reported it landed (in flight before): a flight ended.
    Landed,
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
    /// IMU samples outside the replayed range ([`ReaderConfig::range`]).
    pub outside_range: u64,
    /// The thrust channel's inputs, held for the flight samples.
    pub vertical: VerticalHold,
    armed: bool,
    ever_armed: bool,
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
            outside_range: 0,
            vertical: VerticalHold::default(),
            armed: false,
            ever_armed: false,
            t0_us: None,
        }
    }

    /// One message from `(system, component)` at the caller's time `t_s`.
    pub fn push(&mut self, t_s: f64, system: u8, component: u8, msg: &MavMessage) -> Ingested {
        // the vehicle's autopilot only (once known): a companion's SYS_STATUS is not the battery
        let autopilot = self
            .decoder
            .vehicle()
            .is_none_or(|v| v.component == component);
        if self.decoder.system_id() == Some(system) && autopilot {
            if let Some(ev) = thrust_event(msg) {
                self.apply(t_s, ev);
            }
        }
        let decoded = self.decoder.decode(system, component, msg);
        if let Some(ev) = self.decoder.take_pending() {
            // a mode change: applied before the heartbeat's own event, so
            // that the split precedes any sample after it
            self.apply(t_s, ev);
        }
        match decoded {
            Some(ev) => match self.apply(t_s, ev) {
                Ingested::Armed { armed, disarmed } => match self.decoder.vehicle() {
                    Some(vehicle) => Ingested::Heartbeat {
                        armed,
                        disarmed,
                        vehicle,
                    },
                    None => Ingested::Other,
                },
                other => other,
            },
            None => Ingested::Other,
        }
    }

    /// One decoded event at the caller's time `t_s`, from any format.
    pub fn apply(&mut self, t_s: f64, ev: Event) -> Ingested {
        match ev {
            Event::Armed(a) => {
                self.gate.set_armed(a);
                let disarmed = self.armed && !a;
                self.armed = a;
                self.ever_armed |= a;
                Ingested::Armed { armed: a, disarmed }
            }
            Event::Landed(l) => {
                let flying = self.gate.in_flight();
                self.gate.set_landed(l);
                match flying && !self.gate.in_flight() {
                    true => Ingested::Landed,
                    false => Ingested::Other,
                }
            }
            Event::Reference { roll, pitch } => {
                self.gate.set_reference(roll, pitch);
                Ingested::Other
            }
            Event::ReferenceMode(_) => {
                self.gate.switch_reference();
                Ingested::Other
            }
            Event::Motors(m) => {
                self.vertical.motors(t_s, &m);
                Ingested::Other
            }
            Event::Demand(d) => {
                self.vertical.demand(t_s, d);
                Ingested::Other
            }
            Event::Battery(b) => {
                self.vertical.battery(t_s, b);
                Ingested::Other
            }
            Event::Climb(c) => {
                self.vertical.climb(t_s, c);
                Ingested::Other
            }
            Event::Param(p, v) => {
                self.vertical.param(p, v);
                Ingested::Other
            }
            Event::HoverThrust(h) => {
                self.vertical.hover_thrust(h);
                Ingested::Other
            }
            Event::Imu(_) if self.cfg.range.is_some_and(|r| !r.contains(t_s)) => {
                self.outside_range += 1;
                Ingested::Imu
            }
            Event::Imu(s) => {
                if self.armed {
                    self.vertical.observe_armed(t_s);
                }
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
                            vertical: self.vertical.at(t_s, -s.accel[2]),
                        })
                    }
                    None => {
                        self.rate_out_of_range += 1;
                        Ingested::Imu
                    }
                }
            }
        }
    }

    /// The vehicle was armed at some point.
    pub fn ever_armed(&self) -> bool {
        self.ever_armed
    }
}

/// What reading a log saw.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LogStats {
    /// The log's format.
    pub format: LogFormat,
    /// The reader's counters.
    pub messages: RecordStats,
    /// The sample counters a summary writes.
    pub samples: SampleCounters,
    /// What the decoder dropped.
    pub decode: DecodeCounters,
    /// What the gate rejected.
    pub rejects: Rejects,
    /// In-flight samples not used because the IMU rate is out of range.
    pub rate_out_of_range: u64,
    /// IMU samples outside the replayed range.
    pub outside_range: u64,
    /// Measured IMU rate, Hz.
    pub imu_rate_hz: Option<f64>,
    /// The log's first and last time, us: record timestamps since the Unix
    /// epoch (tlog), the header's start and the largest data timestamp
    /// since boot (ULog, as pyulog), the first and largest `TimeUS` since
    /// boot (DataFlash).
    pub span_us: Option<(u64, u64)>,
    /// The autopilot reported itself armed at some point.
    pub ever_armed: bool,
    /// The thrust channel's inputs read.
    pub vertical: VerticalStats,
}

/// The sample counters of interface.md's `samples`, the one type a replay
/// summary and the daemon's status file both write: the samples used and,
/// per reason, those not used (the gate's, the ingest's, the decoder's).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SampleCounters {
    /// Samples the estimators used.
    pub used: u64,
    /// Samples not used, per reason.
    pub rejected: BTreeMap<&'static str, u64>,
    /// Samples the daemon's queue dropped (the status file; a replay drops
    /// none and does not write it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub queue_drops: Option<u64>,
}

impl SampleCounters {
    /// The counters of an ingest whose messages the decoder `decode`
    /// counted (the ingest's own for MAVLink, an onboard log's decoder's).
    pub fn of(ingest: &Ingest, decode: &DecodeCounters) -> Self {
        let r = &ingest.gate.rejects;
        let rejected = [
            ("nan", r.nan),
            ("saturated", r.saturated),
            ("backwards", r.backwards),
            ("duplicate", r.duplicate),
            ("gap", r.gap),
            ("filled", r.filled),
            ("ground", r.ground),
            ("no_reference", r.no_reference),
            ("clock_restart", r.clock_restart),
            ("rate_out_of_range", ingest.rate_out_of_range),
            ("outside_range", ingest.outside_range),
            ("other_system", decode.other_system),
            ("other_imu_source", decode.other_imu_source),
            ("before_vehicle", decode.before_vehicle),
        ]
        .into_iter()
        .collect();
        Self {
            used: ingest.used,
            rejected,
            queue_drops: None,
        }
    }
}

/// The ingest of one log and what it hands the driver.
struct Feed<'a, F: FnMut(Input)> {
    ingest: Ingest,
    on_input: &'a mut F,
}

impl<F: FnMut(Input)> Feed<'_, F> {
    /// Passes on what `ingested` means to the driver at log time `unix_s`.
    fn pass(&mut self, ingested: Ingested, unix_s: u64) {
        match ingested {
            // no hole before it (nearly every sample): the sample itself,
            // not through the fill's iterator (a copy of it more)
            Ingested::Sample(s) if s.fill.is_none() => (self.on_input)(Input::Sample(s)),
            Ingested::Sample(s) => s
                .with_fill()
                .for_each(|s| (self.on_input)(Input::Sample(s))),
            Ingested::Heartbeat { disarmed: true, .. } | Ingested::Armed { disarmed: true, .. } => {
                (self.on_input)(Input::Control(Control::Disarmed { unix_s }))
            }
            Ingested::Landed => (self.on_input)(Input::Control(Control::Landed)),
            _ => {}
        }
    }

    fn event(&mut self, t_s: f64, unix_s: u64, ev: Event) {
        let ingested = self.ingest.apply(t_s, ev);
        self.pass(ingested, unix_s);
    }

    fn stats(
        self,
        format: LogFormat,
        messages: RecordStats,
        decode: DecodeCounters,
        span_us: Option<(u64, u64)>,
    ) -> LogStats {
        let i = self.ingest;
        LogStats {
            format,
            messages: RecordStats {
                duration_s: span_us.map(|(a, b)| b.saturating_sub(a) as f64 * 1e-6),
                missing_fields: decode.missing_fields,
                ..messages
            },
            samples: SampleCounters::of(&i, &decode),
            decode,
            rejects: i.gate.rejects,
            rate_out_of_range: i.rate_out_of_range,
            outside_range: i.outside_range,
            imu_rate_hz: i.gate.period_s().map(|p| 1.0 / p),
            span_us,
            ever_armed: i.ever_armed,
            vertical: i.vertical.stats(),
        }
    }
}

/// Reads a log (tlog, ULog or DataFlash, by its content) and calls
/// `on_input` with what the estimator driver is fed from it, as the daemon
/// feeds it live: every gated flight sample (short holes filled) and every
/// disarm, at the record's time.
pub fn read_log<R: Read>(
    mut r: R,
    cfg: &ReaderConfig,
    mut on_input: impl FnMut(Input),
) -> io::Result<LogStats> {
    let mut prefix = Vec::with_capacity(SNIFF_BYTES);
    (&mut r).take(SNIFF_BYTES as u64).read_to_end(&mut prefix)?;
    let format = LogFormat::sniff(&prefix);
    let src = io::Cursor::new(prefix).chain(r);
    let mut feed = Feed {
        ingest: Ingest::new(*cfg),
        on_input: &mut on_input,
    };
    match format {
        LogFormat::Tlog => {
            let mut reader = TlogReader::new(src);
            let mut first = None;
            let mut last = 0;
            // records lent, not moved: copying each typed message out was 2 % of a replay
            while let Some(rec) = reader.next_ref()? {
                let t0 = *first.get_or_insert(rec.t_us);
                last = rec.t_us;
                let Some(msg) = &rec.message else { continue };
                let t_s = rec.t_us.saturating_sub(t0) as f64 * 1e-6;
                let ingested = feed.ingest.push(t_s, rec.system_id, rec.component_id, msg);
                feed.pass(ingested, rec.t_us / 1_000_000);
            }
            let decode = feed.ingest.decoder.counters.clone();
            let messages = reader.stats().clone();
            Ok(feed.stats(format, messages, decode, first.map(|f| (f, last))))
        }
        LogFormat::Ulog => {
            let read = ulog::read_events(src, cfg.decoder, |t_us, ev| {
                feed.event(t_us as f64 * 1e-6, t_us / 1_000_000, ev);
            })?;
            Ok(feed.stats(
                format,
                read.stats,
                read.decode,
                Some((read.start_us, read.last_us)),
            ))
        }
        LogFormat::DataFlash => {
            let read = dataflash::read_events(src, cfg.decoder, |t_us, ev| {
                feed.event(t_us as f64 * 1e-6, t_us / 1_000_000, ev);
            })?;
            Ok(feed.stats(format, read.stats, read.decode, read.span_us))
        }
    }
}
