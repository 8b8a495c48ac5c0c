//! Everything that goes out: frames to the vehicle's link and the output
//! links (signed where a key is set), the latest estimate at 2 Hz as
//! NAMED_VALUE_FLOAT, texts held until the vehicle is known, the 1 Hz
//! HEARTBEAT.

use super::link::VehicleLink;
use super::signing::Signer;
use crate::detect::Severity;
use crate::mavlink::dialect::MavMessage;
use crate::mavlink::encode;
use crate::pipeline::Output;
use std::time::Duration;
use tokio::time::Instant;

/// The outgoing side of the daemon.
pub struct Publisher {
    link: Option<VehicleLink>,
    outputs: Vec<VehicleLink>,
    component_id: u8,
    seq: u8,
    signer: Option<Signer>,
    /// Sends that failed.
    pub send_errors: u64,
    /// The latest estimate worth publishing.
    pub latest: Option<Output>,
    pending_texts: Vec<(Severity, String)>,
    next_heartbeat: Instant,
    next_values: Instant,
}

impl Publisher {
    /// A publisher as `component_id`, to `outputs` besides the vehicle's link.
    pub fn new(
        component_id: u8,
        outputs: Vec<VehicleLink>,
        signer: Option<Signer>,
        now: Instant,
    ) -> Self {
        Self {
            link: None,
            outputs,
            component_id,
            seq: 0,
            signer,
            send_errors: 0,
            latest: None,
            pending_texts: Vec::new(),
            next_heartbeat: now,
            next_values: now,
        }
    }

    /// The signer, if signing is on.
    pub fn signer(&self) -> Option<&Signer> {
        self.signer.as_ref()
    }

    /// Our component id.
    pub fn component_id(&self) -> u8 {
        self.component_id
    }

    /// The vehicle's link of this session (None between sessions).
    pub fn set_link(&mut self, link: Option<VehicleLink>) {
        self.link = link;
    }

    /// Sends `msg` as the vehicle's system `system` to every link.
    pub async fn send(&mut self, system: u8, msg: &MavMessage) {
        let header = ::mavlink::MavHeader {
            system_id: system.into(),
            component_id: self.component_id,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        let signed = self.signer.as_ref().map(|s| s.sign(header, msg));
        for c in self.link.iter().chain(&self.outputs) {
            if let Err(e) = c.send(&header, msg, signed.as_ref()).await {
                self.send_errors += 1;
                tracing::debug!("send: {e}");
            }
        }
    }

    /// A text now, or once the vehicle is known.
    pub async fn text(&mut self, system: Option<u8>, sev: Severity, text: String) {
        match system {
            Some(s) => self.send(s, &encode::status_text(sev, &text)).await,
            None => self.pending_texts.push((sev, text)),
        }
    }

    /// Sends the texts held back, the heartbeat and the values when due;
    /// true when a heartbeat went out.
    pub async fn periodic(
        &mut self,
        system: u8,
        now: Instant,
        started: Instant,
        stale: bool,
    ) -> bool {
        for (sev, text) in std::mem::take(&mut self.pending_texts) {
            self.send(system, &encode::status_text(sev, &text)).await;
        }
        let beat = now >= self.next_heartbeat;
        if beat {
            self.next_heartbeat = next_deadline(self.next_heartbeat, Duration::from_secs(1), now);
            self.send(system, &encode::heartbeat()).await;
        }
        if now >= self.next_values {
            self.next_values = next_deadline(self.next_values, Duration::from_millis(500), now);
            let ms = (now - started).as_millis() as u32;
            self.values(system, ms, stale).await;
        }
        beat
    }

    /// When the next heartbeat or values are due (the session's timer
    /// wakes then, so the 2 Hz and 1 Hz are kept exactly).
    pub fn next_due(&self) -> Instant {
        self.next_heartbeat.min(self.next_values)
    }

    /// MASS, MASS_SD, DMASS, MASS_THR (where the thrust channel has a
    /// mass) and MASS_EKF of the latest estimate, MASS_EKF last (a ground
    /// station may take it as the end of a set); NaN once
    /// when stale, then nothing until data returns.
    async fn values(&mut self, system: u8, time_boot_ms: u32, stale: bool) {
        let Some(out) = self.latest.clone() else {
            return;
        };
        let values = [
            ("MASS", out.mass.map(|m| m.mass)),
            ("MASS_SD", out.mass.map(|m| m.sd())),
            ("DMASS", out.change_kg),
            ("MASS_THR", out.mass_thrust.map(|m| m.mass)),
            ("MASS_EKF", out.mass_ekf.map(|m| m.mass)),
        ];
        for (name, v) in values {
            if let Some(v) = v {
                let v = if stale { f64::NAN } else { v };
                self.send(system, &encode::named_value(name, v, time_boot_ms))
                    .await;
            }
        }
        if stale {
            self.latest = None;
        }
    }
}

/// The deadline after `last` at `period`, kept on its grid (no drift from
/// late wake-ups), and never in the past.
fn next_deadline(last: Instant, period: Duration, now: Instant) -> Instant {
    let next = last + period;
    if next > now { next } else { now + period }
}
