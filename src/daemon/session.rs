//! The session loop: frames in (signature check, decode, ingest, a batch
//! of samples for the estimator), estimator events out (alerts at once),
//! and the periodic work (heartbeat, values at 2 Hz, stream requests, link
//! and IMU watchdogs, status file, the counters line). Its parts each have
//! one job: [`VehicleState`], [`Publisher`], [`Status`] and the
//! [`Handover`] to the estimator.

use super::estimator::EstimatorEvent;
use super::handover::Handover;
use super::link::{self, VehicleLink};
use super::publisher::Publisher;
use super::received::Received;
use super::report::Report;
use super::signing::Verdict;
use super::status::{Status, StatusFile};
use super::thrust_watch::ThrustWatch;
use super::udp;
use super::vehicle::VehicleState;
use crate::config::{Config, ImuSource, LandAction};
use crate::detect::Severity;
use crate::ingest::{Ingest, Ingested, SampleCounters};
use crate::logs::id_counts::IdCounts;
use crate::mavlink::dialect::{
    HIGHRES_IMU_DATA, MavCmd, MavMessage, MavResult, RAW_IMU_DATA, RC_CHANNELS_DATA,
    SCALED_IMU_DATA, SCALED_IMU2_DATA, SCALED_IMU3_DATA,
};
use crate::mavlink::encode;
use crate::mavlink::frame::Catalogue;
use crate::pipeline::Output;
use crate::sample::Control;
use ::mavlink::MessageData;
use std::future::Future;
use std::time::Duration;
use tokio::sync::mpsc;
use tokio::time::Instant;

/// How often "waiting for a vehicle heartbeat" is said while none is heard.
const WAITING_LOG: Duration = Duration::from_secs(10);

/// The period of the session's own timer (watchdogs, heartbeat, values).
const TICK: Duration = Duration::from_millis(250);

#[derive(Debug, PartialEq, Eq)]
pub(super) enum Ended {
    Shutdown,
    Closed,
}

/// The session's state, kept across reconnects.
pub(super) struct Session {
    cfg: Config,
    ingest: Ingest,
    handover: Handover,
    vehicle: VehicleState,
    publisher: Publisher,
    /// Every counter of the status file (and of the [`Report`] at the end).
    status: Status,
    /// Whether the thrust channel sees its streams.
    thrust: ThrustWatch,
    /// Frames received and used, per message id (into `status.messages`).
    frames: IdCounts,
    /// The message ids' names.
    catalogue: Catalogue,
    status_file: Option<StatusFile>,
    started: Instant,
    /// Tell systemd about readiness and the watchdog.
    notify: bool,
    next_status: Instant,
    next_log: Instant,
    next_waiting_log: Instant,
    /// The vehicle's link, for the log.
    link_name: String,
}

impl Session {
    pub fn new(
        cfg: Config,
        ingest: Ingest,
        handover: Handover,
        publisher: Publisher,
        status: Status,
        status_file: Option<StatusFile>,
        notify: bool,
    ) -> Self {
        let now = Instant::now();
        Self {
            next_log: now + Duration::from_secs_f64(cfg.daemon.log_interval_s),
            thrust: ThrustWatch::new(cfg.estimator.thrust_channel, now),
            cfg,
            ingest,
            handover,
            vehicle: VehicleState::default(),
            publisher,
            status,
            frames: IdCounts::default(),
            catalogue: Catalogue::default(),
            status_file,
            started: now,
            notify,
            next_status: now,
            next_waiting_log: now,
            link_name: String::new(),
        }
    }

    /// Runs one link's session until it closes or `shutdown` resolves.
    pub async fn run(
        &mut self,
        link: &VehicleLink,
        events: &mut mpsc::UnboundedReceiver<EstimatorEvent>,
        shutdown: &mut std::pin::Pin<&mut impl Future<Output = ()>>,
    ) -> Ended {
        // a stream link is read by a task of its own; UDP by a thread that
        // drains it on a timer (no wake-up per datagram: src/daemon/udp.rs)
        let (tx, mut rx) = mpsc::channel::<Vec<Received>>(1024);
        let receiver = match link {
            VehicleLink::Stream(conn) => {
                let rconn = conn.clone();
                Some(tokio::spawn(async move {
                    loop {
                        let r = link::receive(&rconn).await;
                        let closed = matches!(r, Received::Closed(_));
                        if tx.send(vec![r]).await.is_err() || closed {
                            break;
                        }
                    }
                }))
            }
            VehicleLink::Udp(u) => {
                let period = Duration::from_millis(self.cfg.daemon.udp_drain_ms);
                if let Err(e) = udp::spawn_reader(u.clone(), period, tx) {
                    tracing::error!("starting the UDP reader thread: {e}");
                    return Ended::Closed;
                }
                None
            }
        };
        self.publisher.set_link(Some(link.clone()));
        // the periodic work: at least every TICK, and when the publisher's
        // next heartbeat or values are due
        let timer = tokio::time::sleep_until(Instant::now());
        tokio::pin!(timer);
        let ended = 'session: loop {
            tokio::select! {
                batch = rx.recv() => {
                    let Some(batch) = batch else { break Ended::Closed };
                    // one clock reading per batch: its frames arrived
                    // within one drain period
                    let now = Instant::now();
                    for r in batch {
                        if let Some(e) = self.on_received(r, now).await {
                            break 'session e;
                        }
                    }
                }
                Some(ev) = events.recv() => self.on_estimator(ev).await,
                _ = &mut timer => {
                    self.periodic().await;
                    let now = Instant::now();
                    // the publisher's deadlines move only once the vehicle is known
                    let due = match self.vehicle.id {
                        Some(_) => self.publisher.next_due().max(now),
                        None => now + TICK,
                    };
                    timer.as_mut().reset(due.min(now + TICK));
                }
                _ = &mut *shutdown => break Ended::Shutdown,
            }
        };
        if let Some(r) = receiver {
            r.abort();
        }
        self.handover.flush();
        self.publisher.set_link(None);
        self.vehicle.link_up = false;
        ended
    }

    /// One receive; `Some` when the link ended.
    async fn on_received(&mut self, r: Received, now: Instant) -> Option<Ended> {
        match r {
            Received::Frame(raw) => self.on_frame(&raw, now).await,
            Received::Bad => self.status.messages.corrupt += 1,
            Received::Closed(e) => {
                tracing::warn!("link: {e}");
                return Some(Ended::Closed);
            }
        }
        None
    }

    /// Checks a frame's signature (counting what is dropped), then handles it.
    async fn on_frame(&mut self, raw: &::mavlink::MAVLinkMessageRaw, now: Instant) {
        let verdict = match self.publisher.signer() {
            Some(s) => {
                let v = s.verdict(raw);
                match v {
                    Verdict::Valid => self.status.signed_valid += 1,
                    Verdict::Unsigned => self.status.unsigned += 1,
                    Verdict::Invalid => self.status.bad_signature += 1,
                }
                // a wrong key or a replay is never used, required or not
                if v == Verdict::Invalid || (s.require && v != Verdict::Valid) {
                    return;
                }
                Some(v)
            }
            None => None,
        };
        let id = raw.message_id();
        let name = self.catalogue.lookup(id).map_or("UNKNOWN", |(_, n)| n);
        self.frames.count(id, name);
        let Some((h, msg)) = link::decode(raw) else {
            self.status.messages.undecodable += 1;
            return;
        };
        let trusted = verdict.is_none_or(|v| v == Verdict::Valid);
        self.on_message(h, &msg, trusted, now).await;
    }

    /// `trusted`: validly signed, or no signing configured.
    async fn on_message(
        &mut self,
        h: ::mavlink::MavHeader,
        msg: &MavMessage,
        trusted: bool,
        now: Instant,
    ) {
        let t_s = (now - self.started).as_secs_f64();
        match self
            .ingest
            .push(t_s, h.system_id.min(255) as u8, h.component_id, msg)
        {
            Ingested::Sample(s) => {
                self.vehicle.imu(now);
                self.handover.sample(&s, now);
            }
            Ingested::Imu => self.vehicle.imu(now),
            Ingested::Heartbeat {
                disarmed, vehicle, ..
            } => {
                if self.vehicle.heard(vehicle, now) {
                    self.request_streams().await;
                }
                if disarmed {
                    self.handover
                        .control(Control::Disarmed { unix_s: unix_now() });
                    self.vehicle.land_sent = false;
                }
            }
            Ingested::Landed => self.handover.control(Control::Landed),
            Ingested::Armed { .. } | Ingested::Other => {}
        }
        match msg {
            MavMessage::COMMAND_ACK(a) if a.command == MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => {
                if a.result == MavResult::MAV_RESULT_ACCEPTED {
                    self.status.stream_acks += 1;
                } else {
                    tracing::warn!(result = ?a.result, "the autopilot refused a stream request");
                    self.status.stream_refusals += 1;
                }
            }
            MavMessage::COMMAND_LONG(c)
                if c.command == MavCmd::MAV_CMD_USER_1
                    && self.vehicle.id.is_some_and(|v| v.system == c.target_system)
                    && (c.target_component == self.publisher.component_id()
                        || c.target_component == 0) =>
            {
                self.on_calibration_command(f64::from(c.param1), trusted)
                    .await;
            }
            _ => {}
        }
    }

    async fn on_calibration_command(&mut self, kg: f64, trusted: bool) {
        // with a key configured, a calibration is never accepted unsigned
        let ok = trusted && kg.is_finite() && (0.0..=crate::units::MAX_MASS_KG).contains(&kg);
        if !trusted {
            tracing::warn!("unsigned calibration command refused");
        }
        if ok {
            self.handover.control(if kg > 0.0 {
                Control::CalibrationStart {
                    mass_kg: kg,
                    until_disarmed: true,
                }
            } else {
                Control::CalibrationCancel
            });
        }
        if let Some(v) = self.vehicle.id {
            let ack = encode::command_ack(MavCmd::MAV_CMD_USER_1, ok);
            self.publisher.send(v.system, &ack).await;
        }
    }

    async fn request_streams(&mut self) {
        let Some(v) = self.vehicle.id else { return };
        let imu = match self.cfg.input.imu_source.mavlink() {
            Some(ImuSource::HighresImu) => HIGHRES_IMU_DATA::ID,
            Some(ImuSource::ScaledImu) => SCALED_IMU_DATA::ID,
            Some(ImuSource::ScaledImu2) => SCALED_IMU2_DATA::ID,
            Some(ImuSource::ScaledImu3) => SCALED_IMU3_DATA::ID,
            Some(_) => RAW_IMU_DATA::ID,
            None if v.px4 => HIGHRES_IMU_DATA::ID,
            None => RAW_IMU_DATA::ID,
        };
        let d = &self.cfg.daemon;
        let streams = [
            (imu, d.imu_stream_hz),
            (RC_CHANNELS_DATA::ID, d.rc_stream_hz),
        ];
        let thrust = super::thrust_streams::streams(v.px4);
        for (id, hz) in streams.into_iter().chain(thrust) {
            let msg = encode::set_message_interval((v.system, v.component), id, 1e6 / hz);
            self.publisher.send(v.system, &msg).await;
        }
        for msg in super::thrust_streams::param_requests((v.system, v.component)) {
            self.publisher.send(v.system, &msg).await;
        }
        self.status.stream_requests += 1;
    }

    async fn on_estimator(&mut self, ev: EstimatorEvent) {
        let system = self.vehicle.id.map(|v| v.system);
        match ev {
            EstimatorEvent::Output(out, arrived) => {
                self.count_alerts(&out);
                self.status.change(&out);
                for a in &out.alerts {
                    self.publisher
                        .text(system, a.severity, a.text.clone())
                        .await;
                    let land = a.severity == Severity::Critical
                        && self.cfg.alerts.land_action == LandAction::Land
                        && !self.vehicle.land_sent;
                    if let (true, Some(t)) = (land, self.vehicle.target()) {
                        self.publisher.send(t.0, &encode::nav_land(t)).await;
                        self.vehicle.land_sent = true;
                    }
                }
                if let Some(c) = out.change.filter(|_| self.thrust.status().enabled) {
                    // which channel decided: a ground station sees only texts and values
                    let text = format!("Change decided by {}", channel_name(c.channel));
                    self.publisher.text(system, Severity::Info, text).await;
                }
                if !out.alerts.is_empty() {
                    // from the arrival of the sample whose re-solve raised
                    // them to the STATUSTEXT leaving
                    let ms = arrived.elapsed().as_secs_f64() * 1e3;
                    self.status.alert_delay_ms_last = Some(ms);
                    self.status.alert_delay_ms_max = self.status.alert_delay_ms_max.max(ms);
                }
                self.keep_latest(out);
            }
            EstimatorEvent::Text(sev, text) => {
                tracing::info!("{text}");
                self.publisher.text(system, sev, text).await;
            }
        }
    }

    /// An event that came after the link closed (the last samples'
    /// decisions): counted and kept for the status file, not sent.
    pub fn record_late(&mut self, ev: EstimatorEvent) {
        if let EstimatorEvent::Output(out, _) = ev {
            self.count_alerts(&out);
            self.status.change(&out);
            self.keep_latest(out);
        }
    }

    /// Every alert of a re-solve, counted, kept in the status file and logged.
    fn count_alerts(&mut self, out: &Output) {
        for a in &out.alerts {
            self.status.alert(a);
            tracing::warn!(severity = ?a.severity, "{}", a.text);
        }
    }

    /// The re-solve as the estimate to publish, when it has one.
    fn keep_latest(&mut self, out: Box<Output>) {
        if out.mass.is_some() || out.ratio.iter().any(|r| r.is_some()) {
            self.publisher.latest = Some(*out);
        }
    }

    async fn periodic(&mut self) {
        let now = Instant::now();
        let d = &self.cfg.daemon;
        let (link_timeout, no_imu) = (
            Duration::from_secs_f64(d.link_timeout_s),
            Duration::from_secs_f64(d.no_imu_s),
        );
        self.handover.flush_if_stale(now);
        if self.vehicle.id.is_none() && now >= self.next_waiting_log {
            self.next_waiting_log = now + WAITING_LOG;
            tracing::info!(link = %self.link_name, "waiting for a vehicle heartbeat");
        }
        if self.vehicle.link_lost(now, link_timeout) {
            tracing::warn!("vehicle heartbeat lost");
        }
        if self.vehicle.imu_went_quiet(now, self.started, no_imu) {
            self.status.no_imu_events += 1;
            tracing::warn!("no IMU data");
            self.warn_pilot("Mass estimator: no IMU data").await;
        }
        let imu = self.vehicle.imu_current(now, no_imu);
        if self
            .thrust
            .update(now, &self.ingest.vertical.counters, imu, no_imu)
        {
            tracing::warn!("no thrust data: the thrust channel's streams stopped");
            self.warn_pilot("Mass estimator: no thrust data").await;
        }
        if let Some(v) = self.vehicle.id {
            let beat = self
                .publisher
                .periodic(v.system, now, self.started, self.vehicle.stale)
                .await;
            if beat {
                self.notify_systemd(sd_notify::NotifyState::Watchdog);
            }
        }
        if now >= self.next_status {
            self.next_status = now + Duration::from_secs(1);
            self.write_status();
        }
        if now >= self.next_log {
            self.next_log = now + Duration::from_secs_f64(self.cfg.daemon.log_interval_s);
            tracing::info!(
                messages = self.frames.total(),
                samples = self.ingest.used,
                queue_drops = self.handover.dropped(),
                rejected = ?self.ingest.gate.rejects,
                "counters"
            );
        }
    }

    /// A WARNING to the pilot about the estimator's inputs (not an alert).
    async fn warn_pilot(&mut self, text: &str) {
        let system = self.vehicle.id.map(|v| v.system);
        self.publisher
            .text(system, Severity::Warning, text.into())
            .await;
    }

    /// The vehicle's link, named in the log.
    pub fn set_link_name(&mut self, name: String) {
        self.link_name = name;
    }

    /// A message to the pilot (and the ground station).
    pub async fn say(&mut self, severity: Severity, text: String) {
        self.publisher.text(None, severity, text).await;
    }

    /// Tells systemd `state`, where the daemon runs under it.
    pub fn notify_systemd(&self, state: sd_notify::NotifyState<'_>) {
        if self.notify {
            let _ = sd_notify::notify(&[state]);
        }
    }

    /// The counters at the end (after the estimator thread stopped and its
    /// late events were recorded), the status file written a last time.
    pub fn finish(&mut self) -> Report {
        self.write_status();
        Report::of(&self.status)
    }

    /// The status file, with the counters of every part.
    fn write_status(&mut self) {
        self.refresh_status();
        if let Some(file) = self.status_file.as_mut() {
            file.write(&self.status);
        }
    }

    /// The counters of every part into the status.
    fn refresh_status(&mut self) {
        let s = &mut self.status;
        // read and by_type anew from the frame counter, the rest as counted
        s.messages.read = 0;
        s.messages.by_type.clear();
        s.messages.missing_fields = self.ingest.decoder.counters.missing_fields;
        self.frames.add_to(&mut s.messages);
        s.samples = SampleCounters {
            queue_drops: Some(self.handover.dropped()),
            ..SampleCounters::of(&self.ingest, &self.ingest.decoder.counters)
        };
        s.imu_rate_hz = self.ingest.gate.period_s().map(|p| 1.0 / p);
        s.vehicle = self.vehicle.id.map(|v| v.system);
        s.link_up = self.vehicle.link_up;
        s.stale = self.vehicle.stale;
        s.send_errors = self.publisher.send_errors;
        s.set_estimate(self.publisher.latest.as_ref());
        s.thrust_channel = self.thrust.status();
    }
}

/// A channel as a pilot reads it.
fn channel_name(c: crate::pipeline::Channel) -> &'static str {
    match c {
        crate::pipeline::Channel::Drag => "the drag channel",
        crate::pipeline::Channel::Thrust => "the thrust channel",
        crate::pipeline::Channel::Both => "both channels",
    }
}

fn unix_now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}
