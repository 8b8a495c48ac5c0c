//! The thrust channel's inputs held at the IMU samples: the latest motor
//! outputs (or, where a vehicle gives none, the latest collective demand)
//! and battery reading, each with its age, and the parameters that say
//! which outputs are motors and what their range is. At each flight sample
//! [`VerticalHold::at`] makes the [`VerticalSample`]: the body-z specific
//! force `f_z = -a_z` (FRD) with the held command, or none where the
//! command is older than [`STALE_S`].
//!
//! A PWM `p` of a motor channel becomes the output fraction
//!
//! ```text
//! x = clamp((p - p_min) / (p_max - p_min), 0, 1)
//! ```
//!
//! with `(p_min, p_max)` the first of: MOT_PWM_MIN/MAX (where not 0),
//! PWM_MAIN_MIN/MAX, RC3_MIN/MAX (ArduPilot's motor range where MOT_PWM_*
//! are 0 or absent; never on PX4, where RC3 is only the pilot's stick),
//! else 1000/2000 us. The motor channels are those whose
//! SERVOn_FUNCTION is a motor (33 to 40: motors 1 to 8), else the first
//! `n` channels, `n` from FRAME_CLASS, CA_ROTOR_COUNT or the MAV_TYPE
//! (parameter or heartbeat), else 4.

use crate::sample::{MAX_MOTORS, ThrustSource, VerticalSample};
use crate::thrust_curve::ThrustCurve;
use crate::thrust_inputs::{
    Battery, BatterySource, Climb, ClimbSource, Demand, DemandSource, MAX_CHANNELS, MotorOutputs,
    OutputUnit, ThrustParam,
};
use serde::Serialize;

/// A motor command older than this at an IMU sample is stale: no vertical
/// sample, s.
pub const STALE_S: f64 = 0.5;
/// A battery reading older than this is not used (the battery changes
/// slowly; some logs write it at 1 Hz), s.
pub const BATTERY_STALE_S: f64 = 2.0;
/// A climb rate older than this is not used: CTUN and VFR_HUD come at 4
/// to 10 Hz, a rate older than a block says nothing of it, s.
pub const CLIMB_STALE_S: f64 = 0.5;
/// A climb rate beyond this is not a multicopter's (a unit or a filter
/// gone wrong): dropped, m/s.
const MAX_CLIMB_M_S: f64 = 30.0;
/// A motor output fraction further than this outside 0..1 is not a motor
/// command (a wrong range or a channel that is no motor): the record is
/// dropped.
const FRACTION_SLACK: f64 = 0.25;

/// Counters of the thrust channel's inputs, in the style of the gate's
/// rejects.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct VerticalCounters {
    /// Motor-output records used.
    pub motor_records: u64,
    /// Demand records used.
    pub demand_records: u64,
    /// Battery records used.
    pub battery_records: u64,
    /// Thrust parameters read.
    pub params: u64,
    /// PX4 hover-thrust-estimate records (the cross-check).
    pub hover_thrust_records: u64,
    /// Motor-output records dropped: a motor channel missing, not finite,
    /// or far outside its range.
    pub bad_outputs: u64,
    /// Demand records dropped: not finite or outside 0..1.
    pub bad_demand: u64,
    /// Battery records without a usable voltage.
    pub bad_battery: u64,
    /// Climb-rate records used.
    pub climb_records: u64,
    /// Climb-rate records dropped: not finite or beyond a multicopter's.
    pub bad_climb: u64,
    /// Vertical samples with a fresh climb rate.
    pub climb_samples: u64,
    /// Records of a less preferred source than the one in use (PWMs beside
    /// actuator_motors, a second demand or battery message).
    pub other_source: u64,
    /// Flight samples with a vertical sample.
    pub samples: u64,
    /// Flight samples whose latest command was stale.
    pub stale: u64,
    /// Flight samples before any command.
    pub none: u64,
    /// IMU samples while armed (before the gate: with or without a pilot
    /// reference, at any rate).
    pub armed_imu: u64,
    /// Of those, the ones with a fresh command held.
    pub armed_with_command: u64,
}

/// The parameters read, by name ([`ThrustParam`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Params {
    expo: Option<f64>,
    spin_min: Option<f64>,
    spin_max: Option<f64>,
    thr_mdl_fac: Option<f64>,
    mot_pwm: [Option<f64>; 2],
    pwm_main: [Option<f64>; 2],
    rc3: [Option<f64>; 2],
    bat_volt: [Option<f64>; 2],
    servo_function: [Option<u8>; MAX_CHANNELS],
    frame_class: Option<u8>,
    rotor_count: Option<u8>,
    vehicle_type: Option<u8>,
    /// A PX4 parameter was read: RC3 is then the pilot's throttle, no motor range.
    px4: bool,
}

/// Where the PWM range came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PwmRangeFrom {
    /// MOT_PWM_MIN/MAX.
    MotPwm,
    /// PWM_MAIN_MIN/MAX.
    PwmMain,
    /// RC3_MIN/MAX.
    Rc3,
    /// 1000/2000 us: no parameter said.
    Default,
}

impl Params {
    fn set(&mut self, p: ThrustParam, v: f64) {
        self.px4 |= matches!(
            p,
            ThrustParam::ThrMdlFac
                | ThrustParam::PwmMainMin
                | ThrustParam::PwmMainMax
                | ThrustParam::RotorCount
        );
        let small = |v: f64| (v.is_finite() && (0.0..=255.0).contains(&v)).then_some(v as u8);
        match p {
            ThrustParam::ThstExpo => self.expo = Some(v),
            ThrustParam::SpinMin => self.spin_min = Some(v),
            ThrustParam::SpinMax => self.spin_max = Some(v),
            ThrustParam::ThrMdlFac => self.thr_mdl_fac = Some(v),
            ThrustParam::MotPwmMin => self.mot_pwm[0] = Some(v),
            ThrustParam::MotPwmMax => self.mot_pwm[1] = Some(v),
            ThrustParam::PwmMainMin => self.pwm_main[0] = Some(v),
            ThrustParam::PwmMainMax => self.pwm_main[1] = Some(v),
            ThrustParam::Rc3Min => self.rc3[0] = Some(v),
            ThrustParam::Rc3Max => self.rc3[1] = Some(v),
            ThrustParam::BatVoltMax => self.bat_volt[1] = Some(v),
            ThrustParam::BatVoltMin => self.bat_volt[0] = Some(v),
            ThrustParam::ServoFunction(n) => {
                if let Some(slot) = self.servo_function.get_mut(usize::from(n).wrapping_sub(1)) {
                    *slot = small(v);
                }
            }
            ThrustParam::FrameClass => self.frame_class = small(v),
            ThrustParam::RotorCount => self.rotor_count = small(v),
            ThrustParam::VehicleType => self.vehicle_type = small(v),
        }
    }

    /// The PWM range of the motors (module docs).
    fn pwm_range(&self) -> (f64, f64, PwmRangeFrom) {
        let ok = |r: [Option<f64>; 2]| match r {
            [Some(lo), Some(hi)] if lo > 0.0 && hi > lo && hi.is_finite() => Some((lo, hi)),
            _ => None,
        };
        [
            (self.mot_pwm, PwmRangeFrom::MotPwm),
            (self.pwm_main, PwmRangeFrom::PwmMain),
            (
                if self.px4 { [None; 2] } else { self.rc3 },
                PwmRangeFrom::Rc3,
            ),
        ]
        .into_iter()
        .find_map(|(r, from)| ok(r).map(|(lo, hi)| (lo, hi, from)))
        .unwrap_or((1000.0, 2000.0, PwmRangeFrom::Default))
    }

    /// Motors of the frame, where a parameter says.
    fn frame_motors(&self) -> Option<usize> {
        let of_class = |c: u8| match c {
            1 => Some(4),
            2 | 5 => Some(6),
            3 | 4 => Some(8),
            7 => Some(3),
            _ => None,
        };
        let of_type = |t: u8| match t {
            2 => Some(4),
            13 => Some(6),
            14 => Some(8),
            15 => Some(3),
            _ => None,
        };
        self.frame_class
            .and_then(of_class)
            .or(self.rotor_count.map(usize::from).filter(|n| *n > 0))
            .or(self.vehicle_type.and_then(of_type))
            .map(|n| n.min(MAX_MOTORS))
    }

    /// The output channels (0-based) of motors 1, 2, ... for PWM outputs.
    fn motor_channels(&self) -> ([usize; MAX_MOTORS], usize) {
        let mut ch = [0; MAX_MOTORS];
        let mut n = 0;
        for (motor, slot) in ch.iter_mut().enumerate() {
            let function = 33 + motor as u8;
            if let Some(c) = self
                .servo_function
                .iter()
                .position(|f| *f == Some(function))
            {
                *slot = c;
                n = motor + 1;
            } else {
                break;
            }
        }
        if n == 0 {
            n = self.frame_motors().unwrap_or(4);
            for (i, slot) in ch.iter_mut().enumerate() {
                *slot = i;
            }
        }
        (ch, n)
    }

    /// The thrust curve the parameters state (PX4's defaults where only
    /// THR_MDL_FAC gives the expo, ArduPilot's otherwise), each parameter
    /// read in place of its default.
    fn curve(&self) -> ThrustCurve {
        let base = match (self.expo, self.thr_mdl_fac) {
            (None, Some(_)) => ThrustCurve::PX4_DEFAULT,
            _ => ThrustCurve::ARDUPILOT_DEFAULT,
        };
        ThrustCurve {
            expo: self.expo.or(self.thr_mdl_fac).unwrap_or(base.expo),
            spin_min: self.spin_min.unwrap_or(base.spin_min),
            spin_max: self.spin_max.unwrap_or(base.spin_max),
            voltage_ref_v: self.bat_volt[1]
                .filter(|v| *v > 0.0)
                .unwrap_or(base.voltage_ref_v),
            ..base
        }
    }
}

/// What the hold saw: which sources it read and how many samples got a
/// vertical sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct VerticalStats {
    /// The counters.
    pub counters: VerticalCounters,
    /// The motor outputs' unit in use, where any was read.
    pub motors: Option<OutputUnit>,
    /// The demand message in use, where any was read.
    pub demand: Option<DemandSource>,
    /// The battery message in use, where any was read.
    pub battery: Option<BatterySource>,
    /// The climb rate's message in use, where any was read.
    pub climb: Option<ClimbSource>,
    /// Motors per vertical sample from motor outputs.
    pub motor_count: Option<u8>,
    /// The PWM range used, us, and where it came from.
    pub pwm_range: (f64, f64, PwmRangeFrom),
    /// The curve the parameters state.
    pub curve: ThrustCurve,
    /// Mean collective command (mean motor output, or the demand) over the
    /// vertical samples.
    pub mean_collective: Option<f64>,
    /// Mean of PX4's hover thrust estimate, where logged.
    pub mean_hover_thrust: Option<f64>,
}

/// The held inputs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VerticalHold {
    params: Params,
    /// Latest motor fractions, their count, unit and time.
    motors: Option<([f32; MAX_MOTORS], u8, OutputUnit, f64)>,
    demand: Option<(f64, DemandSource, f64)>,
    demand_source: Option<DemandSource>,
    battery: Option<(Battery, f64)>,
    battery_source: Option<BatterySource>,
    climb: Option<(f64, f64)>,
    climb_source: Option<ClimbSource>,
    collective_sum: f64,
    hover_sum: f64,
    /// What was used and dropped.
    pub counters: VerticalCounters,
}

impl VerticalHold {
    /// A thrust parameter.
    pub fn param(&mut self, p: ThrustParam, value: f64) {
        self.counters.params += 1;
        self.params.set(p, value);
    }

    /// A PX4 hover thrust estimate (counted and averaged: a cross-check).
    pub fn hover_thrust(&mut self, value: f64) {
        if value.is_finite() {
            self.counters.hover_thrust_records += 1;
            self.hover_sum += value;
        }
    }

    /// A record of output channels at `t_s`.
    pub fn motors(&mut self, t_s: f64, m: &MotorOutputs) {
        if self.motors.is_some_and(|(_, _, unit, _)| unit > m.unit) {
            self.counters.other_source += 1;
            return;
        }
        match self.fractions(m) {
            Some((x, n)) => {
                self.counters.motor_records += 1;
                self.motors = Some((x, n, m.unit, t_s));
            }
            None => self.counters.bad_outputs += 1,
        }
    }

    /// The motor fractions of a record and their count; None where a motor
    /// channel is missing or bad.
    fn fractions(&self, m: &MotorOutputs) -> Option<([f32; MAX_MOTORS], u8)> {
        let ch = m.channels();
        let (lo, hi, _) = self.params.pwm_range();
        let (idx, n) = match m.unit {
            OutputUnit::Pwm => self.params.motor_channels(),
            OutputUnit::Fraction => (
                std::array::from_fn(|i| i),
                self.params
                    .frame_motors()
                    .unwrap_or_else(|| ch.iter().take_while(|v| v.is_finite()).count())
                    .min(MAX_MOTORS),
            ),
        };
        if n == 0 {
            return None;
        }
        let mut x = [0.0f32; MAX_MOTORS];
        for (slot, &c) in x.iter_mut().zip(&idx[..n]) {
            let v = f64::from(*ch.get(c)?);
            let f = match m.unit {
                OutputUnit::Pwm => ThrustCurve::fraction_of_pwm(v, lo, hi)?,
                OutputUnit::Fraction => v,
            };
            if !f.is_finite() || !(-FRACTION_SLACK..=1.0 + FRACTION_SLACK).contains(&f) {
                return None;
            }
            *slot = f.clamp(0.0, 1.0) as f32;
        }
        Some((x, n as u8))
    }

    /// A collective demand at `t_s`.
    pub fn demand(&mut self, t_s: f64, d: Demand) {
        if let Some(c) = d.climb {
            self.climb(t_s, c);
        }
        if *self.demand_source.get_or_insert(d.source) != d.source {
            self.counters.other_source += 1;
        } else if d.value.is_finite() && (0.0..=1.0 + FRACTION_SLACK).contains(&d.value) {
            self.counters.demand_records += 1;
            self.demand = Some((d.value.min(1.0), d.source, t_s));
        } else {
            self.counters.bad_demand += 1;
        }
    }

    /// A climb rate at `t_s`.
    pub fn climb(&mut self, t_s: f64, c: Climb) {
        if *self.climb_source.get_or_insert(c.source) != c.source {
            self.counters.other_source += 1;
        } else if c.m_s.is_finite() && c.m_s.abs() <= MAX_CLIMB_M_S {
            self.counters.climb_records += 1;
            self.climb = Some((c.m_s, t_s));
        } else {
            self.counters.bad_climb += 1;
        }
    }

    /// A battery reading at `t_s`.
    pub fn battery(&mut self, t_s: f64, b: Battery) {
        if *self.battery_source.get_or_insert(b.source) != b.source {
            self.counters.other_source += 1;
        } else if b.voltage_v.is_some_and(|v| v.is_finite() && v > 0.0) {
            self.counters.battery_records += 1;
            self.battery = Some((b, t_s));
        } else {
            self.counters.bad_battery += 1;
        }
    }

    /// An IMU sample at `t_s` while armed, before the gate: counted, with
    /// whether a fresh command is held (the thrust channel's coverage
    /// whatever the drag channel's gate makes of the sample).
    pub fn observe_armed(&mut self, t_s: f64) {
        self.counters.armed_imu += 1;
        let fresh = |at: f64| (t_s - at).abs() <= STALE_S;
        if self.motors.is_some_and(|m| fresh(m.3)) || self.demand.is_some_and(|d| fresh(d.2)) {
            self.counters.armed_with_command += 1;
        }
    }

    /// The vertical sample of a flight sample at `t_s` with body-z
    /// specific force `specific_force` (up positive); None where no fresh
    /// command is held.
    pub fn at(&mut self, t_s: f64, specific_force: f64) -> Option<VerticalSample> {
        // a record stamped a little after the IMU sample (file order) is fresh too
        let fresh = |at: f64| (t_s - at).abs() <= STALE_S;
        let (motors, motor_count, source) = match (self.motors, self.demand) {
            (Some((x, n, _, at)), _) if fresh(at) => (x, n, ThrustSource::Motors),
            (_, Some((d, _, at))) if fresh(at) => {
                let mut x = [0.0; MAX_MOTORS];
                x[0] = d as f32;
                (x, 1, ThrustSource::Demand)
            }
            (None, None) => {
                self.counters.none += 1;
                return None;
            }
            _ => {
                self.counters.stale += 1;
                return None;
            }
        };
        let battery = self
            .battery
            .filter(|(_, at)| (t_s - at).abs() <= BATTERY_STALE_S)
            .map(|(b, _)| b);
        self.counters.samples += 1;
        let climb_m_s = self
            .climb
            .filter(|(_, at)| (t_s - at).abs() <= CLIMB_STALE_S)
            .map(|(c, _)| c as f32);
        self.counters.climb_samples += u64::from(climb_m_s.is_some());
        let n = usize::from(motor_count);
        self.collective_sum += motors[..n].iter().map(|v| f64::from(*v)).sum::<f64>() / n as f64;
        Some(VerticalSample {
            specific_force,
            motors,
            motor_count,
            source,
            voltage_v: battery.and_then(|b| b.voltage_v),
            current_a: battery.and_then(|b| b.current_a),
            climb_m_s,
        })
    }

    /// What the hold saw.
    pub fn stats(&self) -> VerticalStats {
        let c = self.counters;
        let mean = |sum: f64, n: u64| (n > 0).then(|| sum / n as f64);
        VerticalStats {
            counters: c,
            motors: self.motors.map(|(_, _, unit, _)| unit),
            demand: self.demand.map(|(_, s, _)| s),
            battery: self.battery.map(|(b, _)| b.source),
            climb: self.climb_source,
            motor_count: self.motors.map(|(_, n, _, _)| n),
            pwm_range: self.params.pwm_range(),
            curve: self.params.curve(),
            mean_collective: mean(self.collective_sum, c.samples),
            mean_hover_thrust: mean(self.hover_sum, c.hover_thrust_records),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pwm(values: &[f32]) -> MotorOutputs {
        MotorOutputs::new(OutputUnit::Pwm, values.iter().copied())
    }

    #[test]
    fn pwms_become_fractions_of_the_parameters_range_on_the_motor_channels() {
        let mut h = VerticalHold::default();
        // no parameters: 1000..2000, the first four channels
        h.motors(0.0, &pwm(&[1500.0, 1600.0, 1400.0, 1500.0, 900.0]));
        let v = h.at(0.1, 9.8).unwrap();
        assert_eq!(v.outputs(), &[0.5, 0.6, 0.4, 0.5]);
        assert_eq!(v.source, ThrustSource::Motors);
        // MOT_PWM_MIN 0 falls back to RC3, motors on channels 5 to 8
        for (p, v) in [
            (ThrustParam::MotPwmMin, 0.0),
            (ThrustParam::MotPwmMax, 0.0),
            (ThrustParam::Rc3Min, 1100.0),
            (ThrustParam::Rc3Max, 1900.0),
        ] {
            h.param(p, v);
        }
        for (ch, motor) in [(5, 1), (6, 2), (7, 3), (8, 4)] {
            h.param(ThrustParam::ServoFunction(ch), f64::from(32 + motor));
        }
        assert_eq!(h.stats().pwm_range, (1100.0, 1900.0, PwmRangeFrom::Rc3));
        h.motors(
            1.0,
            &pwm(&[0.0, 0.0, 0.0, 0.0, 1500.0, 1100.0, 1900.0, 1300.0]),
        );
        let v = h.at(1.0, 9.8).unwrap();
        assert_eq!(v.outputs(), &[0.5, 0.0, 1.0, 0.25]);
        // a motor channel that is not there: dropped, the last one held
        h.motors(1.1, &pwm(&[1500.0; 6]));
        assert_eq!(h.counters.bad_outputs, 1);
        assert_eq!(h.at(1.2, 9.8).unwrap().outputs(), &[0.5, 0.0, 1.0, 0.25]);
    }

    #[test]
    fn stale_commands_give_no_sample_and_motors_beat_a_demand() {
        let mut h = VerticalHold::default();
        assert_eq!(h.at(0.0, 9.8), None);
        assert_eq!(h.counters.none, 1);
        h.demand(
            0.0,
            Demand {
                value: 0.4,
                source: DemandSource::Ctun,
                climb: None,
            },
        );
        let v = h.at(0.2, 9.8).unwrap();
        assert_eq!((v.source, v.outputs()), (ThrustSource::Demand, &[0.4][..]));
        assert_eq!(h.at(0.6, 9.8), None);
        assert_eq!(h.counters.stale, 1);
        h.motors(0.6, &pwm(&[1500.0; 4]));
        h.demand(
            0.6,
            Demand {
                value: 0.45,
                source: DemandSource::Ctun,
                climb: None,
            },
        );
        assert_eq!(h.at(0.7, 9.8).unwrap().source, ThrustSource::Motors);
        // a second demand message is not interleaved with the first
        h.demand(
            0.7,
            Demand {
                value: 0.9,
                source: DemandSource::VfrHud,
                climb: None,
            },
        );
        assert_eq!(h.counters.other_source, 1);
    }

    #[test]
    fn the_climb_rate_is_held_with_its_age_and_one_source() {
        let mut h = VerticalHold::default();
        h.motors(0.0, &pwm(&[1500.0; 4]));
        assert_eq!(h.at(0.0, 9.8).unwrap().climb_m_s, None);
        // CTUN's climb rate travels with its demand
        let ctun = |c| Demand {
            value: 0.4,
            source: DemandSource::Ctun,
            climb: Some(Climb {
                m_s: c,
                source: ClimbSource::Ctun,
            }),
        };
        h.demand(0.0, ctun(1.25));
        assert_eq!(h.at(0.1, 9.8).unwrap().climb_m_s, Some(1.25));
        // a second source is not interleaved; a wild value is dropped
        let lp = Climb {
            m_s: -3.0,
            source: ClimbSource::LocalPositionNed,
        };
        h.climb(0.2, lp);
        h.demand(0.3, ctun(f64::NAN));
        h.demand(0.3, ctun(45.0));
        assert_eq!((h.counters.other_source, h.counters.bad_climb), (1, 2));
        h.motors(0.4, &pwm(&[1500.0; 4]));
        assert_eq!(h.at(0.4, 9.8).unwrap().climb_m_s, Some(1.25));
        // stale after CLIMB_STALE_S
        assert_eq!(
            h.at(0.0 + CLIMB_STALE_S + 0.05, 9.8).unwrap().climb_m_s,
            None
        );
        assert_eq!(h.stats().climb, Some(ClimbSource::Ctun));
    }

    #[test]
    fn fractions_beat_pwms_and_battery_is_held_with_its_age() {
        let mut h = VerticalHold::default();
        h.param(ThrustParam::RotorCount, 4.0);
        h.motors(
            0.0,
            &MotorOutputs::new(OutputUnit::Fraction, [0.5, 0.5, 0.5, 0.5, f32::NAN]),
        );
        h.motors(0.0, &pwm(&[1900.0; 4]));
        assert_eq!(h.counters.other_source, 1);
        h.battery(
            0.0,
            Battery {
                voltage_v: Some(16.0),
                current_a: None,
                source: BatterySource::Bat,
            },
        );
        h.battery(
            0.1,
            Battery {
                voltage_v: None,
                current_a: Some(3.0),
                source: BatterySource::Bat,
            },
        );
        assert_eq!(h.counters.bad_battery, 1);
        let v = h.at(0.1, 9.7).unwrap();
        assert_eq!(v.outputs(), &[0.5; 4]);
        assert_eq!((v.voltage_v, v.current_a), (Some(16.0), None));
        h.motors(3.0, &MotorOutputs::new(OutputUnit::Fraction, [0.5; 4]));
        assert_eq!(h.at(3.0, 9.7).unwrap().voltage_v, None);
        let st = h.stats();
        assert_eq!(st.motors, Some(OutputUnit::Fraction));
        assert_eq!(st.mean_collective, Some(0.5));
    }
}
