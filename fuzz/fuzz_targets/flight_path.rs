//! Valid frames with arbitrary contents (IMU extremes, NaN and Inf, time
//! going back and jumping, arming and disarming, sticks, other systems)
//! through ingest, gate and the pipeline with a calibration: never a panic,
//! every estimate finite.
#![no_main]

use libfuzzer_sys::fuzz_target;
use massest::drag_law::{DragLaw, ReferenceFlight};
use massest::mavlink::dialect::{
    HEARTBEAT_DATA, HIGHRES_IMU_DATA, MavAutopilot, MavMessage, MavModeFlag, MavType, RAW_IMU_DATA, RC_CHANNELS_DATA,
};
use massest::pipeline::{Pipeline, PipelineConfig};
use massest::replay::{Ingest, Ingested};
use massest::settings;

fn f32_of(b: &[u8]) -> f32 {
    f32::from_le_bytes([b[0], b[1], b[2], b[3]])
}

fuzz_target!(|data: &[u8]| {
    let law = DragLaw::from_one(ReferenceFlight { mass: 0.455, a: 0.79, var_a: 1e-4 }, 0.0).unwrap();
    let defaults = settings::defaults();
    let mut ingest = Ingest::new(settings::reader(&defaults));
    let mut pipe: Option<Pipeline> = None;
    let mut t_us: u64 = 0;
    for chunk in data.chunks_exact(16) {
        let sys = if chunk[1] & 0x80 != 0 { 2 } else { 1 };
        // time: mostly forward by 5 ms, sometimes back, sometimes hours ahead
        t_us = match chunk[1] & 0x07 {
            0 => t_us.saturating_sub(u64::from(chunk[2]) * 1000),
            1 => t_us + 3_600_000_000,
            _ => t_us + 5000,
        };
        let msg = match chunk[0] % 5 {
            0 => MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                mavtype: MavType::MAV_TYPE_QUADROTOR,
                autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
                base_mode: if chunk[3] & 1 == 1 { MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED } else { MavModeFlag::empty() },
                ..Default::default()
            }),
            1 => MavMessage::RAW_IMU(RAW_IMU_DATA {
                time_usec: t_us,
                xacc: i16::from_le_bytes([chunk[4], chunk[5]]),
                yacc: i16::from_le_bytes([chunk[6], chunk[7]]),
                zacc: -1000,
                xgyro: i16::from_le_bytes([chunk[8], chunk[9]]),
                ygyro: i16::from_le_bytes([chunk[10], chunk[11]]),
                ..Default::default()
            }),
            2 => MavMessage::HIGHRES_IMU(HIGHRES_IMU_DATA {
                time_usec: t_us,
                xacc: f32_of(&chunk[4..8]),
                yacc: f32_of(&chunk[8..12]),
                xgyro: f32_of(&chunk[12..16]),
                ..Default::default()
            }),
            _ => MavMessage::RC_CHANNELS(RC_CHANNELS_DATA {
                chan1_raw: u16::from_le_bytes([chunk[4], chunk[5]]),
                chan2_raw: u16::from_le_bytes([chunk[6], chunk[7]]),
                ..Default::default()
            }),
        };
        if let Ingested::Sample(s) = ingest.push(t_us as f64 * 1e-6, sys, 1, &msg) {
            let p = pipe.get_or_insert_with(|| {
                // the shortest settings the segment estimator takes: half-second
                // blocks, first estimate after 4 s, scan over 5 s
                let mut c: PipelineConfig = settings::pipeline(&defaults);
                c.min_window_s = 4.0;
                c.window_s = 5.0;
                c.solve_every_s = 0.5;
                Pipeline::new(c, s.period_s, 2, Some(vec![law, law])).unwrap()
            });
            if s.new_segment {
                p.break_segment();
            }
            if let Some(out) = p.push(s.sensor_s, &s.axes) {
                if let Some(m) = out.mass {
                    assert!(m.mass.is_finite() && m.var.is_finite(), "{m:?}");
                }
            }
        }
    }
});
