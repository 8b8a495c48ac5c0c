//! One link session: frames in (signature check, decode, ingest, queue),
//! estimator events out (alerts at once), and the periodic work
//! (heartbeat, values at 2 Hz, stream requests, link and IMU watchdogs,
//! status file, the counters line).

use super::estimator::{EstimatorEvent, Work};
use super::link::{self, Conn, Received};
use super::signing::Verdict;
use super::{HIGHRES_IMU, RAW_IMU, RC_CHANNELS, State};
use crate::config::LandAction;
use crate::detect::Severity;
use crate::ingest::Ingested;
use crate::mavlink::dialect::{MavAutopilot, MavCmd, MavMessage, MavResult};
use crate::mavlink::encode;
use std::future::Future;
use std::time::Duration;
use tokio::sync::mpsc;
use tokio::time::Instant;

#[derive(Debug, PartialEq, Eq)]
pub(super) enum Ended {
    Shutdown,
    Closed,
}

pub(super) async fn session(
    conn: &Conn,
    outputs: &[Conn],
    state: &mut State,
    events: &mut mpsc::UnboundedReceiver<EstimatorEvent>,
    shutdown: &mut std::pin::Pin<&mut impl Future<Output = ()>>,
) -> Ended {
    let (tx, mut rx) = mpsc::channel(8192);
    let rconn = conn.clone();
    let receiver = tokio::spawn(async move {
        loop {
            let r = link::receive(&rconn).await;
            let closed = matches!(r, Received::Closed(_));
            if tx.send(r).await.is_err() || closed {
                break;
            }
        }
    });
    let mut tick = tokio::time::interval(Duration::from_millis(50));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let ended = loop {
        tokio::select! {
            r = rx.recv() => match r {
                Some(Received::Frame(raw)) => on_frame(conn, outputs, state, &raw).await,
                Some(Received::Bad) => state.status.messages.corrupt += 1,
                Some(Received::Closed(e)) => {
                    tracing::warn!("link: {e}");
                    break Ended::Closed;
                }
                None => break Ended::Closed,
            },
            Some(ev) = events.recv() => on_estimator(conn, outputs, state, ev).await,
            _ = tick.tick() => periodic(conn, outputs, state).await,
            _ = &mut *shutdown => break Ended::Shutdown,
        }
    };
    receiver.abort();
    ended
}

async fn send(conn: &Conn, outputs: &[Conn], state: &mut State, msg: &MavMessage) {
    let Some((sys, _)) = state.vehicle else {
        return;
    };
    let header = ::mavlink::MavHeader {
        system_id: sys.into(),
        component_id: state.cfg.daemon.component_id,
        sequence: state.seq,
    };
    state.seq = state.seq.wrapping_add(1);
    use ::mavlink::AsyncMavConnection;
    let signed = state.signer.as_ref().map(|s| s.sign(header, msg));
    for c in std::iter::once(conn).chain(outputs) {
        let r = match &signed {
            Some(raw) => c.send_raw(raw).await,
            None => c.send(&header, msg).await,
        };
        if let Err(e) = r {
            state.status.send_errors += 1;
            tracing::debug!("send: {e}");
        }
    }
}

/// Checks a frame's signature (counting what is dropped), then handles it.
async fn on_frame(
    conn: &Conn,
    outputs: &[Conn],
    state: &mut State,
    raw: &::mavlink::MAVLinkMessageRaw,
) {
    let verdict = match &state.signer {
        Some(s) => s.verdict(raw),
        None => Verdict::Unsigned,
    };
    if let Some(s) = &state.signer {
        match verdict {
            Verdict::Valid => state.status.signed_valid += 1,
            Verdict::Unsigned => state.status.unsigned += 1,
            Verdict::Invalid => state.status.bad_signature += 1,
        }
        if s.require && verdict != Verdict::Valid {
            return;
        }
        if verdict == Verdict::Invalid {
            // a wrong key or a replay is never used, required or not
            return;
        }
    }
    let Some((h, msg)) = link::decode(raw) else {
        state.status.messages.corrupt += 1;
        return;
    };
    let trusted = state.signer.is_none() || verdict == Verdict::Valid;
    on_message(conn, outputs, state, h, &msg, trusted).await;
}

/// `trusted`: validly signed, or no signing configured.
async fn on_message(
    conn: &Conn,
    outputs: &[Conn],
    state: &mut State,
    h: ::mavlink::MavHeader,
    msg: &MavMessage,
    trusted: bool,
) {
    state.report.messages += 1;
    state.status.messages.read += 1;
    let (sys, comp) = (h.system_id.min(255) as u8, h.component_id);
    let now = Instant::now();
    let t_s = (now - state.started).as_secs_f64();
    match state.ingest.push(t_s, sys, comp, msg) {
        Ingested::Sample(s) => {
            state.last_imu = Some(now);
            state.report.samples += 1;
            for s in s.with_fill() {
                state.queue.push(Work::Sample(s, now.into_std()));
            }
        }
        Ingested::Imu => state.last_imu = Some(now),
        Ingested::Heartbeat { disarmed, .. } => {
            if state.vehicle.is_none() {
                state.vehicle = Some((sys, comp));
                if let MavMessage::HEARTBEAT(hb) = msg {
                    state.px4 = hb.autopilot == MavAutopilot::MAV_AUTOPILOT_PX4;
                }
                tracing::info!(system = sys, component = comp, "vehicle heard");
            }
            state.last_vehicle = Some(now);
            if !state.link_up {
                state.link_up = true;
                request_streams(conn, outputs, state).await;
            }
            if disarmed {
                state.queue.push(Work::Disarmed);
                state.land_sent = false;
            }
        }
        Ingested::Other => {}
    }
    match msg {
        MavMessage::COMMAND_ACK(a) if a.command == MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => {
            if a.result == MavResult::MAV_RESULT_ACCEPTED {
                state.status.stream_acks += 1;
            } else {
                tracing::warn!(result = ?a.result, "the autopilot refused a stream request");
                state.status.stream_refusals += 1;
            }
        }
        MavMessage::COMMAND_LONG(c)
            if c.command == MavCmd::MAV_CMD_USER_1
                && state.vehicle.is_some_and(|v| v.0 == c.target_system)
                && (c.target_component == state.cfg.daemon.component_id
                    || c.target_component == 0) =>
        {
            let kg = f64::from(c.param1);
            // with a key configured, a calibration is never accepted unsigned
            let ok = trusted && kg.is_finite() && (0.0..=100.0).contains(&kg);
            if !trusted {
                tracing::warn!("unsigned calibration command refused");
            }
            if ok {
                state.queue.push(Work::Calibrate((kg > 0.0).then_some(kg)));
            }
            send(
                conn,
                outputs,
                state,
                &encode::command_ack(MavCmd::MAV_CMD_USER_1, ok),
            )
            .await;
        }
        _ => {}
    }
}

async fn request_streams(conn: &Conn, outputs: &[Conn], state: &mut State) {
    let Some(v) = state.vehicle else { return };
    let imu = match state.cfg.input.imu_source {
        crate::config::ImuSource::HighresImu => HIGHRES_IMU,
        crate::config::ImuSource::Auto if state.px4 => HIGHRES_IMU,
        crate::config::ImuSource::ScaledImu => 26,
        crate::config::ImuSource::ScaledImu2 => 116,
        crate::config::ImuSource::ScaledImu3 => 129,
        _ => RAW_IMU,
    };
    let d = state.cfg.daemon.clone();
    for (id, hz) in [(imu, d.imu_stream_hz), (RC_CHANNELS, d.rc_stream_hz)] {
        let msg = encode::set_message_interval(v, id, 1e6 / hz);
        send(conn, outputs, state, &msg).await;
    }
    state.status.stream_requests += 1;
}

async fn on_estimator(conn: &Conn, outputs: &[Conn], state: &mut State, ev: EstimatorEvent) {
    match ev {
        EstimatorEvent::Output(out, arrived) => {
            for a in &out.alerts {
                state.report.alerts += 1;
                state.status.alerts += 1;
                tracing::warn!(severity = ?a.severity, "{}", a.text);
                send(
                    conn,
                    outputs,
                    state,
                    &encode::status_text(a.severity, &a.text),
                )
                .await;
                if a.severity == Severity::Critical
                    && state.cfg.alerts.land_action == LandAction::Land
                    && !state.land_sent
                {
                    if let Some(v) = state.vehicle {
                        send(conn, outputs, state, &encode::nav_land(v)).await;
                        state.land_sent = true;
                    }
                }
            }
            if !out.alerts.is_empty() {
                // from the arrival of the sample whose re-solve raised them to the STATUSTEXT leaving
                let ms = arrived.elapsed().as_secs_f64() * 1e3;
                state.status.alert_delay_ms_last = Some(ms);
                state.status.alert_delay_ms_max = state.status.alert_delay_ms_max.max(ms);
            }
            if out.mass.is_some() || out.ratio.iter().any(|r| r.is_some()) {
                state.latest = Some(*out);
            }
        }
        EstimatorEvent::Text(sev, text) => {
            tracing::info!("{text}");
            if state.vehicle.is_some() {
                send(conn, outputs, state, &encode::status_text(sev, &text)).await;
            } else {
                state.pending_texts.push((sev, text));
            }
        }
    }
}

async fn periodic(conn: &Conn, outputs: &[Conn], state: &mut State) {
    let now = Instant::now();
    let cfg = state.cfg.daemon.clone();
    if state.link_up
        && state
            .last_vehicle
            .is_some_and(|t| now - t > Duration::from_secs_f64(cfg.link_timeout_s))
    {
        tracing::warn!("vehicle heartbeat lost");
        state.link_up = false;
    }
    if state.vehicle.is_some() {
        for (sev, text) in std::mem::take(&mut state.pending_texts) {
            send(conn, outputs, state, &encode::status_text(sev, &text)).await;
        }
    }
    let imu_quiet = state
        .last_imu
        .is_none_or(|t| now - t > Duration::from_secs_f64(cfg.no_imu_s));
    let waited = now - state.started > Duration::from_secs_f64(cfg.no_imu_s);
    if state.vehicle.is_some() && imu_quiet && waited && !state.stale {
        state.stale = true;
        state.status.no_imu_events += 1;
        tracing::warn!("no IMU data");
        send(
            conn,
            outputs,
            state,
            &encode::status_text(Severity::Warning, "Mass estimator: no IMU data"),
        )
        .await;
    } else if !imu_quiet && state.stale {
        state.stale = false;
    }
    if now >= state.next_heartbeat {
        state.next_heartbeat = now + Duration::from_secs(1);
        send(conn, outputs, state, &encode::heartbeat()).await;
        if state.notify {
            let _ = sd_notify::notify(&[sd_notify::NotifyState::Watchdog]);
        }
    }
    if now >= state.next_values {
        state.next_values = now + Duration::from_millis(500);
        publish_values(conn, outputs, state).await;
    }
    if now >= state.next_status {
        state.next_status = now + Duration::from_secs(1);
        write_status(state);
    }
    if now >= state.next_log {
        state.next_log = now + Duration::from_secs_f64(cfg.log_interval_s);
        let s = &state.status;
        tracing::info!(
            messages = s.messages.read,
            samples = state.ingest.used,
            queue_drops = state.queue.dropped(),
            rejected = ?state.ingest.gate.rejects,
            "counters"
        );
    }
}

async fn publish_values(conn: &Conn, outputs: &[Conn], state: &mut State) {
    let Some(out) = state.latest.clone() else {
        return;
    };
    let ms = (Instant::now() - state.started).as_millis() as u32;
    let stale = state.stale;
    let values: Vec<(&str, f64)> = [
        ("MASS", out.mass.map(|m| m.mass)),
        ("MASS_SD", out.mass.map(|m| m.sd())),
        ("DMASS", out.change_kg),
        ("MASS_EKF", out.mass_ekf.map(|m| m.mass)),
    ]
    .into_iter()
    .filter_map(|(n, v)| v.map(|v| (n, if stale { f64::NAN } else { v })))
    .collect();
    for (name, v) in values {
        send(conn, outputs, state, &encode::named_value(name, v, ms)).await;
    }
    if stale {
        // said once as NaN; nothing more until data returns
        state.latest = None;
    }
}

pub(super) fn write_status(state: &mut State) {
    let Some(path) = state.status_file.clone() else {
        return;
    };
    state.status.samples.used = state.ingest.used;
    state.status.samples.queue_drops = state.queue.dropped();
    state.status.samples.rejected = state.ingest.gate.rejects;
    state.status.imu_rate_hz = state.ingest.gate.period_s().map(|p| 1.0 / p);
    state.status.vehicle = state.vehicle.map(|v| v.0);
    state.status.link_up = state.link_up;
    state.status.stale = state.stale;
    state.status.set_estimate(state.latest.as_ref());
    if let Err(e) = state.status.write(&path) {
        tracing::warn!("status file {}: {e}", path.display());
    }
}
