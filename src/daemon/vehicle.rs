//! What the session knows of the vehicle: who it is (from the decoder),
//! whether its heartbeat and its IMU stream are current, and whether a
//! NAV_LAND was already asked for this flight.

use crate::mavlink::decode::VehicleId;
use std::time::Duration;
use tokio::time::Instant;

/// The vehicle's state as the session sees it.
#[derive(Debug, Default)]
pub struct VehicleState {
    /// Who it is, once its autopilot's heartbeat was heard.
    pub id: Option<VehicleId>,
    last_heard: Option<Instant>,
    /// Its heartbeat is current.
    pub link_up: bool,
    last_imu: Option<Instant>,
    /// No IMU data: the estimate is stale.
    pub stale: bool,
    /// NAV_LAND was sent this flight.
    pub land_sent: bool,
}

impl VehicleState {
    /// `(system, component)` to address, once known.
    pub fn target(&self) -> Option<(u8, u8)> {
        self.id.map(|v| (v.system, v.component))
    }

    /// A heartbeat from the vehicle; true when the link just came up
    /// (streams are to be requested).
    pub fn heard(&mut self, id: VehicleId, now: Instant) -> bool {
        if self.id.is_none() {
            tracing::info!(
                system = id.system,
                component = id.component,
                px4 = id.px4,
                "vehicle heard"
            );
        }
        self.id = Some(id);
        self.last_heard = Some(now);
        !std::mem::replace(&mut self.link_up, true)
    }

    /// An IMU sample arrived.
    pub fn imu(&mut self, now: Instant) {
        self.last_imu = Some(now);
    }

    /// An IMU sample arrived within `timeout`.
    pub fn imu_current(&self, now: Instant, timeout: Duration) -> bool {
        self.last_imu.is_some_and(|t| now - t <= timeout)
    }

    /// True once when the heartbeat has been missing for `timeout`.
    pub fn link_lost(&mut self, now: Instant, timeout: Duration) -> bool {
        let lost = self.link_up && self.last_heard.is_some_and(|t| now - t > timeout);
        if lost {
            self.link_up = false;
        }
        lost
    }

    /// True once when the IMU has been quiet for `timeout` while the
    /// vehicle is known (and `started` that long ago); clears when it returns.
    pub fn imu_went_quiet(&mut self, now: Instant, started: Instant, timeout: Duration) -> bool {
        let quiet = self.last_imu.is_none_or(|t| now - t > timeout);
        let waited = now - started > timeout;
        if self.id.is_some() && quiet && waited && !self.stale {
            self.stale = true;
            return true;
        }
        if !quiet {
            self.stale = false;
        }
        false
    }
}
