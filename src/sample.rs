//! The data the estimators work on: one axis's samples and series, and
//! the gated flight sample and control inputs the estimator driver is fed.
//! Plain data, so that the simulator, the ingest and the daemon share it
//! without importing one another.
//!
//! Everything the estimators see is in SI units and in the paper's sign
//! convention: `gyro` is the body rate that drives the axis (rad/s), `accel`
//! the specific force it produces (`a_y = a v`, m/s^2), `reference` the
//! pilot's attitude command (rad). On FRD axes (ArduPilot, PX4) the roll
//! axis is `(gyro x, -accel y)` and the pitch axis `(gyro y, +accel x)`.

use crate::error::{EstimateError, Result, ensure_finite};

/// One sample of one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisSample {
    /// Body rate, rad/s.
    pub gyro: f64,
    /// Specific force, paper sign, m/s^2.
    pub accel: f64,
    /// Pilot reference, rad or normalised stick.
    pub reference: f64,
}

/// Missing samples to fill before a sample: the estimators assume a
/// uniform grid, so a short hole (a lost or rejected sample) is filled by
/// linear interpolation from the last good sample; a long one is a gap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fill {
    /// The last good sample before the hole.
    pub from: [AxisSample; 2],
    /// How many samples are missing.
    pub missing: u32,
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
    /// Samples missing just before this one (see [`Fill`]).
    pub fill: Option<Fill>,
    /// The vertical (thrust) channel at this sample; None where the
    /// vehicle streams no motor output or thrust demand.
    pub vertical: Option<VerticalSample>,
}

/// Most motors a vertical sample carries (an octocopter).
pub const MAX_MOTORS: usize = 8;

/// Where a vertical sample's command comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ThrustSource {
    /// Per-motor outputs (SERVO_OUTPUT_RAW, RCOU, actuator_outputs or
    /// actuator_motors): preferred, since they are what the motors get.
    Motors,
    /// A collective thrust demand only (ATTITUDE_TARGET.thrust,
    /// vehicle_thrust_setpoint, CTUN ThO, VFR_HUD.throttle): one value in
    /// `motors[0]`, `motor_count` 1.
    Demand,
}

/// The vertical channel at one IMU sample: the body-z specific force and
/// the latest motor command and battery voltage held at it. The model the
/// thrust estimator reads: `f_z = T / m`, `T = T_max(V) mean_i c(x_i)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerticalSample {
    /// Specific force along the thrust axis, up positive (`-accel z` on
    /// FRD axes: about +9.81 in hover), m/s^2.
    pub specific_force: f64,
    /// Motor outputs as fractions of their output range, 0 (minimum PWM)
    /// to 1 (maximum); the first `motor_count` are used.
    pub motors: [f32; MAX_MOTORS],
    /// Motors in `motors` (1 for a collective demand).
    pub motor_count: u8,
    /// What `motors` holds.
    pub source: ThrustSource,
    /// Battery terminal voltage, V, where it is streamed.
    pub voltage_v: Option<f32>,
    /// Battery current, A, where it is streamed.
    pub current_a: Option<f32>,
    /// The autopilot's climb rate, up positive, m/s, where it is streamed
    /// (DataFlash CTUN `CRt`, ULog vehicle_local_position `-vz`, MAVLink
    /// LOCAL_POSITION_NED `-vz` or VFR_HUD `climb`), held like the
    /// voltage: the latest, none once stale. The thrust channel's inflow
    /// regressor.
    pub climb_m_s: Option<f32>,
}

impl VerticalSample {
    /// The used motor outputs.
    pub fn outputs(&self) -> &[f32] {
        &self.motors[..usize::from(self.motor_count).min(MAX_MOTORS)]
    }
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

/// What the driver is fed, in time order: a sample, which the daemon's
/// mailbox may drop under load, or a control input, which it never drops.
/// Two variants so that the types keep a sample from travelling as
/// control.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Input {
    /// A gated flight sample (its `sensor_s` is the pipeline's clock).
    Sample(FlightSample),
    /// A flight ended or a calibration flight was announced or called off.
    Control(Control),
}

/// A control input of the driver: never dropped, never a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Control {
    /// The vehicle disarmed at `unix_s` (wall or log time): a flight ended.
    Disarmed {
        /// Seconds since the Unix epoch.
        unix_s: u64,
    },
    /// The vehicle reported it landed while armed: the flight ended (its
    /// pooled span, `crate::decide::history`), the arming did not.
    Landed,
    /// The coming flight is a calibration flight at `mass_kg`.
    CalibrationStart {
        /// The known mass, kg.
        mass_kg: f64,
        /// The capture ends (and is calibrated) at the next disarm; false
        /// keeps capturing until [`crate::driver::Driver::take_capture`]
        /// (a whole log).
        until_disarmed: bool,
    },
    /// The announced calibration flight is off.
    CalibrationCancel,
}

/// One axis of a flight, uniformly sampled.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AxisSeries {
    /// Body rate driving the axis, rad/s.
    pub gyro: Vec<f64>,
    /// Specific force along the axis, paper sign, m/s^2.
    pub accel: Vec<f64>,
    /// Pilot's attitude reference, rad.
    pub reference: Vec<f64>,
}

/// The vertical channel of a flight, one entry per IMU sample (as
/// [`VerticalSample`], held at the IMU's rate): what the simulator makes
/// and the log writers write.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VerticalSeries {
    /// Specific force along the thrust axis, up positive, m/s^2.
    pub specific_force: Vec<f64>,
    /// Motor outputs, fractions of their range; the first `motor_count`.
    pub motors: Vec<[f32; MAX_MOTORS]>,
    /// Motors per entry of `motors`.
    pub motor_count: u8,
    /// Battery terminal voltage, V.
    pub voltage_v: Vec<f32>,
    /// Battery current, A.
    pub current_a: Vec<f32>,
    /// The autopilot's climb rate estimate, up positive, m/s (empty: not
    /// logged).
    pub climb_m_s: Vec<f32>,
}

impl VerticalSeries {
    /// Sample `k` as the estimators see it (motor outputs as the source).
    pub fn sample(&self, k: usize) -> VerticalSample {
        VerticalSample {
            specific_force: self.specific_force[k],
            motors: self.motors[k],
            motor_count: self.motor_count,
            source: ThrustSource::Motors,
            voltage_v: self.voltage_v.get(k).copied(),
            current_a: self.current_a.get(k).copied(),
            climb_m_s: self.climb_m_s.get(k).copied(),
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.specific_force.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.specific_force.is_empty()
    }
}

/// A borrowed window of an [`AxisSeries`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisView<'a> {
    /// Body rate driving the axis, rad/s.
    pub gyro: &'a [f64],
    /// Specific force along the axis, paper sign, m/s^2.
    pub accel: &'a [f64],
    /// Pilot's attitude reference, rad.
    pub reference: &'a [f64],
}

impl AxisSeries {
    /// Appends one sample.
    pub fn push(&mut self, s: AxisSample) {
        self.gyro.push(s.gyro);
        self.accel.push(s.accel);
        self.reference.push(s.reference);
    }

    /// The whole series as a view.
    pub fn view(&self) -> AxisView<'_> {
        self.window(0, self.len())
    }

    /// Samples `start..end` (clamped to the series).
    pub fn window(&self, start: usize, end: usize) -> AxisView<'_> {
        let end = end.min(self.len());
        let start = start.min(end);
        AxisView {
            gyro: &self.gyro[start..end],
            accel: &self.accel[start..end],
            reference: &self.reference[start..end],
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.gyro.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.gyro.is_empty()
    }
}

impl AxisView<'_> {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.gyro.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.gyro.is_empty()
    }

    /// Checks equal lengths, a minimum length and finite values.
    pub fn validate(&self, min_len: usize) -> Result<()> {
        let n = self.gyro.len();
        if self.accel.len() != n || self.reference.len() != n {
            return Err(EstimateError::LengthMismatch(format!(
                "gyro {n}, accel {}, reference {}",
                self.accel.len(),
                self.reference.len()
            )));
        }
        if n < min_len {
            return Err(EstimateError::TooShort {
                needed: min_len,
                got: n,
            });
        }
        ensure_finite(self.gyro, "gyro")?;
        ensure_finite(self.accel, "accel")?;
        ensure_finite(self.reference, "reference")
    }
}
