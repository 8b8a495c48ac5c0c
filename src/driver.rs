//! The one estimator driver: timed, decoded input in (flight samples and
//! the events that matter), outputs, alerts and calibrations out. Replay,
//! calibrate, the demo and the daemon only feed it and print or send what
//! it gives, so a replay decides exactly as the daemon.
//!
//! It owns what used to be copied into each of them: building the
//! [`Pipeline`] at the measured sample time (and rebuilding it at a flight
//! break when the IMU rate changed), the breaks themselves, the capture of
//! a calibration flight, and switching to the new calibration it gives.
//! Pure: no I/O, no clock of its own, no threads.

use crate::calibrate::{CalibrateConfig, Capture, from_ratios};
use crate::calibration::{AXES, Calibration};
use crate::detect::Severity;
use crate::drag_law::DragLaw;
use crate::estimate::thrust::ThrustCalibration;
use crate::pipeline::{Output, Pipeline, PipelineConfig};
use crate::sample::{Control, FlightSample, Input};

/// A measured IMU period that differs from the pipeline's by more than
/// this (relative) ends the segment and rebuilds the pipeline at it.
const PERIOD_TOLERANCE: f64 = 0.01;

/// What the driver gives.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A re-solve (sensor time in `t_s`).
    Output(Box<Output>),
    /// A message for the pilot.
    Text(Severity, String),
    /// A calibration flight gave this calibration; the driver uses it from
    /// the next sample on (the caller saves it).
    Calibrated(Box<Calibration>),
}

/// The driver's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct DriverConfig {
    /// The pipeline (it runs at the measured IMU period).
    pub pipeline: PipelineConfig,
    /// Calibration flights.
    pub calibrate: CalibrateConfig,
}

/// The running driver.
#[derive(Debug, Clone)]
pub struct Driver {
    cfg: DriverConfig,
    laws: Option<Vec<DragLaw>>,
    /// The thrust channel's calibration, if the calibration has one.
    thrust_cal: Option<ThrustCalibration>,
    /// The flight's axes the pipeline runs on, as indices into
    /// [`AXES`] (0 roll, 1 pitch): both uncalibrated, the calibrated ones
    /// otherwise (one law each, in order).
    axes: Vec<usize>,
    pipeline: Option<Pipeline>,
    setup_error: Option<String>,
    /// The flight being captured, and whether a disarm ends it.
    capture: Option<(Capture, bool)>,
    events: Vec<Event>,
}

impl Driver {
    /// A driver with the calibration in use (None: ratios only).
    pub fn new(cfg: DriverConfig, calibration: Option<&Calibration>) -> Self {
        Self {
            cfg,
            laws: calibration.map(|c| c.laws()),
            thrust_cal: calibration.and_then(|c| c.thrust),
            axes: calibration.map_or_else(|| (0..AXES.len()).collect(), |c| c.axis_indices()),
            pipeline: None,
            setup_error: None,
            capture: None,
            events: Vec::new(),
        }
    }

    /// Feeds one input; returns what it produced (in order).
    pub fn feed(&mut self, input: Input) -> std::vec::Drain<'_, Event> {
        self.feed_ref(&input)
    }

    /// [`Self::feed`] of an input the caller keeps: the sample is read
    /// where it lies (a copy of it per sample, passed by value, was 1 % of
    /// a replay).
    pub fn feed_ref(&mut self, input: &Input) -> std::vec::Drain<'_, Event> {
        match *input {
            Input::Sample(ref s) => self.sample(s),
            Input::Control(Control::Disarmed { unix_s }) => self.disarmed(unix_s),
            Input::Control(Control::Landed) => {
                // the flight ended: the next take-off starts a pooled span
                if let Some(p) = self.pipeline.as_mut() {
                    p.end_flight();
                }
            }
            Input::Control(Control::CalibrationStart {
                mass_kg,
                until_disarmed,
            }) => {
                let c = Capture::new(mass_kg).with_thrust(self.cfg.pipeline.thrust);
                self.capture = Some((c, until_disarmed));
                if until_disarmed {
                    self.say(
                        Severity::Info,
                        format!("Calibration flight at {mass_kg:.3} kg: fly it"),
                    );
                }
            }
            Input::Control(Control::CalibrationCancel) => {
                if self.capture.take().is_some() {
                    self.say(Severity::Info, "Calibration flight cancelled".into());
                }
            }
        }
        self.events.drain(..)
    }

    /// The pipeline (None before the first flight sample, or when the
    /// settings were refused: see [`Driver::setup_error`]).
    pub fn pipeline(&self) -> Option<&Pipeline> {
        self.pipeline.as_ref()
    }

    /// The sensor time of the sample expected to close the next block
    /// (None before a pipeline exists: hand samples over at once).
    pub fn next_decision_s(&self) -> Option<f64> {
        self.pipeline.as_ref().map(Pipeline::next_decision_s)
    }

    /// Why no pipeline could be built, if so.
    pub fn setup_error(&self) -> Option<&str> {
        self.setup_error.as_deref()
    }

    /// The capture so far, ending it (a whole log as a calibration flight).
    pub fn take_capture(&mut self) -> Option<Capture> {
        self.capture.take().map(|(c, _)| c)
    }

    fn say(&mut self, sev: Severity, text: String) {
        self.events.push(Event::Text(sev, text));
    }

    fn axes(&self) -> usize {
        self.axes.len()
    }

    /// The names of the pipeline's axes, in its order ("roll", "pitch";
    /// "pitch" alone where only the pitch is calibrated).
    pub fn axis_names(&self) -> Vec<&'static str> {
        self.axes.iter().map(|&i| AXES[i]).collect()
    }

    fn sample(&mut self, s: &FlightSample) {
        if let Some((c, _)) = self.capture.as_mut() {
            c.push(s);
        }
        if self.setup_error.is_some() {
            return;
        }
        // the IMU rate changed (a new stream interval, another IMU): the
        // model's discretisation changed, so the segment ends here
        let off = self.pipeline.as_ref().is_some_and(|p| {
            ((s.period_s - p.sample_time()) / p.sample_time()).abs() > PERIOD_TOLERANCE
        });
        if self.pipeline.is_none() || off {
            let history = self.pipeline.take();
            let built = if s.vertical.is_some() && self.cfg.pipeline.thrust_enabled {
                let pc = self.cfg.pipeline.with_thrust_channel();
                let thrust = pc.thrust;
                Pipeline::new(pc, s.period_s, self.axes(), self.laws.clone())
                    .and_then(|p| p.with_thrust(thrust, self.thrust_cal))
            } else {
                let pc = self.cfg.pipeline.clone();
                Pipeline::new(pc, s.period_s, self.axes(), self.laws.clone())
            };
            match built {
                Ok(mut p) => {
                    if let Some(h) = history {
                        // a new IMU rate, the same vehicle: keep what it flew
                        p.continue_from(h);
                    }
                    self.pipeline = Some(p);
                }
                Err(e) => {
                    self.setup_error = Some(e.to_string());
                    return;
                }
            }
        }
        // the flight's axes the pipeline runs on, in its order (the sample
        // as it is when they are the flight's first ones: a copy of it a
        // sample was 1 % of a replay)
        let in_order = self.axes.iter().enumerate().all(|(k, &i)| k == i);
        let mapped;
        let s = if in_order {
            s
        } else {
            let mut axes = s.axes;
            for (slot, &i) in axes.iter_mut().zip(&self.axes) {
                *slot = s.axes[i];
            }
            mapped = FlightSample { axes, ..*s };
            &mapped
        };
        let Some(p) = self.pipeline.as_mut() else {
            return;
        };
        if s.new_segment && !off {
            p.break_segment();
        }
        if let Some(out) = p.push_sample(s) {
            self.events.push(Event::Output(Box::new(out)));
        }
    }

    fn disarmed(&mut self, unix_s: u64) {
        if let Some(p) = self.pipeline.as_mut() {
            p.end_flight();
        }
        if !self.capture.as_ref().is_some_and(|(_, until)| *until) {
            return;
        }
        let Some((c, _)) = self.capture.take() else {
            return;
        };
        let made = c
            .ratios("calibration flight", &self.cfg.calibrate)
            .and_then(|r| from_ratios(vec![r], &self.cfg.calibrate, unix_s));
        match made {
            Ok(cal) => {
                // the roll's lambda, or the pitch's where only it is calibrated
                let lambda = cal
                    .axis_indices()
                    .first()
                    .and_then(|&i| cal.axes.get(AXES[i]))
                    .map_or(f64::NAN, |a| a.lambda_ns_m);
                let text = format!(
                    "Calibrated: lambda {lambda:.3} N s/m at {:.3} kg",
                    c.mass_kg()
                );
                self.say(Severity::Info, text);
                self.laws = Some(cal.laws());
                self.thrust_cal = cal.thrust;
                self.axes = cal.axis_indices();
                // the next flight starts a pipeline on the new laws
                self.pipeline = None;
                self.events.push(Event::Calibrated(Box::new(cal)));
            }
            Err(e) => self.say(Severity::Warning, format!("Calibration failed: {e}")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sample::AxisSample;
    use crate::settings;
    use crate::sim::{Scenario, simulate};

    fn driver() -> Driver {
        Driver::new(settings::driver(&settings::defaults()), None)
    }

    /// GIVEN 30 s at 200 Hz, then the stream at 100 Hz without a gap WHEN
    /// fed THEN the pipeline runs at the new period from the change on,
    /// the first part kept as a segment of its own.
    #[test]
    fn a_new_imu_rate_ends_the_segment_and_rebuilds() {
        let mut d = driver();
        let f = simulate(&Scenario::paper(0.455, 5).with_duration(30.0)).samples();
        let t_end = f.last().unwrap().sensor_s;
        for s in &f {
            d.feed(Input::Sample(*s)).for_each(drop);
        }
        assert_eq!(d.pipeline().unwrap().sample_time(), 0.005);
        for s in f.iter().step_by(2) {
            let mut s = *s;
            s.period_s = 0.01;
            s.sensor_s += t_end + 0.01;
            s.new_segment = false;
            d.feed(Input::Sample(s)).for_each(drop);
        }
        let p = d.pipeline().unwrap();
        assert_eq!(p.sample_time(), 0.01);
        assert_eq!(p.segments().len(), 2, "{:?}", p.segments());
    }

    /// GIVEN a calibration of the pitch alone WHEN a flight whose roll is
    /// still (all zeros) is fed THEN the pipeline runs on the flight's
    /// pitch (named so) and its mass is the pitch's: the calibrated
    /// flight's own mass within its sd (a pipeline on the roll would have
    /// none).
    #[test]
    fn a_pitch_only_calibration_runs_the_pipeline_on_the_pitch() {
        let mut s = Scenario::paper(0.455, 8).with_duration(40.0);
        s.pitch = true;
        let flight = simulate(&s).samples();
        let cfg = crate::settings::defaults();
        let mut cal = crate::calibrate::calibrate_samples(
            "cal",
            0.455,
            flight.iter().copied(),
            &crate::settings::calibrate(&cfg, None),
            0,
        )
        .unwrap();
        cal.axes.remove("roll");
        let mut d = Driver::new(crate::settings::driver(&cfg), Some(&cal));
        assert_eq!(d.axis_names(), vec!["pitch"]);
        let mut last = None;
        for x in &flight {
            let mut x = *x;
            x.axes[0] = AxisSample {
                gyro: 0.0,
                accel: 0.0,
                reference: 0.0,
            };
            for ev in d.feed(Input::Sample(x)) {
                if let Event::Output(o) = ev {
                    last = Some(o);
                }
            }
        }
        let m = last.and_then(|o| o.mass).unwrap();
        assert!((m.mass - 0.455).abs() < 3.0 * m.sd(), "{m:?}");
        assert_eq!(d.pipeline().unwrap().laws().unwrap().len(), 1);
    }

    /// GIVEN a calibration flight announced WHEN it is cancelled THEN the
    /// disarm calibrates nothing; WHEN flown to its disarm THEN a
    /// calibration comes out, and the next flight uses it.
    #[test]
    fn calibration_flight_start_cancel_and_end() {
        let mut cal = Scenario::paper(0.455, 6);
        cal.pitch = true;
        let flight = simulate(&cal).samples();
        let start = Input::Control(Control::CalibrationStart {
            mass_kg: 0.455,
            until_disarmed: true,
        });
        let mut d = driver();
        let ev: Vec<Event> = d.feed(start).collect();
        assert!(matches!(&ev[..], [Event::Text(Severity::Info, t)] if t.contains("0.455")));
        let ev: Vec<Event> = d.feed(Input::Control(Control::CalibrationCancel)).collect();
        assert!(matches!(&ev[..], [Event::Text(_, t)] if t.contains("cancelled")));
        for s in &flight {
            d.feed(Input::Sample(*s)).for_each(drop);
        }
        let ev: Vec<Event> = d
            .feed(Input::Control(Control::Disarmed { unix_s: 7 }))
            .collect();
        assert!(ev.is_empty(), "{ev:?}");

        d.feed(start).for_each(drop);
        for s in &flight {
            d.feed(Input::Sample(*s)).for_each(drop);
        }
        let ev: Vec<Event> = d
            .feed(Input::Control(Control::Disarmed { unix_s: 7 }))
            .collect();
        let cal = ev.iter().find_map(|e| match e {
            Event::Calibrated(c) => Some(c),
            _ => None,
        });
        assert_eq!(cal.map(|c| c.created_unix_s), Some(7), "{ev:?}");
        let mut masses = Vec::new();
        for s in simulate(&Scenario::paper(0.455, 8).with_duration(20.0)).samples() {
            for e in d.feed(Input::Sample(s)) {
                if let Event::Output(o) = e {
                    masses.extend(o.mass);
                }
            }
        }
        let m = masses.last().expect("a mass on the new calibration");
        assert!((m.mass - 0.455).abs() < 4.0 * m.sd(), "{m:?}");
    }
}
