//! Whether the thrust channel is on and seeing data, for the status file
//! and the pilot: a running daemon is never silently blind. The channel
//! is stale when it is on, the IMU is current, and no motor output (nor
//! collective demand) has arrived for `daemon.no_imu_s`: the autopilot
//! stopped streaming SERVO_OUTPUT_RAW, refused it, or never had it. The
//! drag channel still decides then; the thrust channel's decisions wait.

use crate::vertical_hold::VerticalCounters;
use serde::Serialize;
use std::time::Duration;
use tokio::time::Instant;

/// The thrust channel in the status file (`thrust_channel`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ThrustChannelStatus {
    /// `estimator.thrust_channel`.
    pub enabled: bool,
    /// Flight samples that carried a vertical sample (a fresh motor
    /// command with the body-z specific force).
    pub vertical_samples: u64,
    /// Motor-output records (SERVO_OUTPUT_RAW, ACTUATOR_OUTPUT_STATUS) used.
    pub motor_records: u64,
    /// Collective demand records (ATTITUDE_TARGET, VFR_HUD) used.
    pub demand_records: u64,
    /// Battery records (SYS_STATUS, BATTERY_STATUS) used.
    pub battery_records: u64,
    /// Climb-rate records (LOCAL_POSITION_NED, VFR_HUD) used: the thrust
    /// channel's inflow term, the integral of the specific force without.
    pub climb_records: u64,
    /// Vertical samples that carried a fresh climb rate.
    pub climb_samples: u64,
    /// Thrust parameters read: PARAM_VALUEs of the curve's and the motors'
    /// parameters, and the heartbeats' vehicle type (the motor count).
    pub params: u64,
    /// On, the IMU current, and no motor command for `daemon.no_imu_s`.
    pub stale: bool,
    /// How often it went stale.
    pub stale_events: u64,
}

/// Watches the command records' counter for the stale flag.
#[derive(Debug)]
pub struct ThrustWatch {
    status: ThrustChannelStatus,
    commands: u64,
    last_command: Instant,
}

impl ThrustWatch {
    /// A watch from `now`, on when `enabled`.
    pub fn new(enabled: bool, now: Instant) -> Self {
        Self {
            status: ThrustChannelStatus {
                enabled,
                ..ThrustChannelStatus::default()
            },
            commands: 0,
            last_command: now,
        }
    }

    /// Takes the ingest's counters at `now`; true once when the channel
    /// went stale (no command for `timeout` while `imu_current`).
    pub fn update(
        &mut self,
        now: Instant,
        c: &VerticalCounters,
        imu_current: bool,
        timeout: Duration,
    ) -> bool {
        let s = &mut self.status;
        s.vertical_samples = c.samples;
        s.motor_records = c.motor_records;
        s.demand_records = c.demand_records;
        s.battery_records = c.battery_records;
        s.climb_records = c.climb_records;
        s.climb_samples = c.climb_samples;
        s.params = c.params;
        let commands = c.motor_records + c.demand_records;
        if commands != self.commands {
            self.commands = commands;
            self.last_command = now;
            s.stale = false;
            return false;
        }
        let blind = s.enabled && imu_current && now - self.last_command > timeout;
        if blind && !s.stale {
            s.stale = true;
            s.stale_events += 1;
            return true;
        }
        false
    }

    /// What the status file says.
    pub fn status(&self) -> ThrustChannelStatus {
        self.status
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stale_once_when_commands_stop_while_the_imu_continues() {
        let t0 = Instant::now();
        let timeout = Duration::from_secs(1);
        let s = |dt: f64| t0 + Duration::from_secs_f64(dt);
        let mut w = ThrustWatch::new(true, t0);
        let mut c = VerticalCounters {
            motor_records: 10,
            samples: 80,
            ..VerticalCounters::default()
        };
        assert!(!w.update(s(0.5), &c, true, timeout));
        assert_eq!(w.status().vertical_samples, 80);
        // the commands stop; the IMU does not
        assert!(!w.update(s(1.4), &c, true, timeout));
        assert!(w.update(s(1.6), &c, true, timeout));
        assert!(!w.update(s(2.0), &c, true, timeout), "said once");
        assert!(w.status().stale && w.status().stale_events == 1);
        // back
        c.motor_records += 1;
        assert!(!w.update(s(2.1), &c, true, timeout));
        assert!(!w.status().stale);
        // the IMU stopped too: "no IMU data" says it, not this
        assert!(!w.update(s(9.0), &c, false, timeout));
        // off: never stale
        let mut off = ThrustWatch::new(false, t0);
        assert!(!off.update(s(9.0), &VerticalCounters::default(), true, timeout));
        assert!(!off.status().stale && !off.status().enabled);
    }
}
