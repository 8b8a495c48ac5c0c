//! massest: in-flight mass estimation of a multicopter from IMU data and
//! the pilot's commands, after Ho, Linder, Hendeby and Enqvist, "Mass
//! estimation of a quadcopter using IMU data", ICUAS 2017.
//!
//! Layers, bottom up (nothing imports upward, no two files import each
//! other): [`error`], [`units`], [`model`], [`drag_law`], [`thrust_curve`], [`signal`]
//! and [`sample`]; the estimators in [`estimate`]; the simulator [`sim`] and
//! the Monte Carlo [`mc`]. Above them the data path: [`config`], [`gate`],
//! [`detect`], the pipeline's parts in [`decide`] and
//! [`pipeline`], which runs them; the readers [`mavlink`], [`logs`] and
//! [`ingest`]; the capture and fit of calibration flights [`calibrate`];
//! the one estimator [`driver`]. At the top what feeds the driver:
//! [`replay`] and [`calibrate_logs`]; [`settings`], which maps the
//! configuration onto all of them; the service [`daemon`] and [`demo`].

#![forbid(unsafe_code)]

pub mod calibrate;
pub mod calibrate_logs;
pub mod calibration;
pub mod config;
pub mod daemon;
pub mod decide;
pub mod demo;
pub mod detect;
pub mod drag_law;
pub mod driver;
pub mod error;
pub mod estimate;
pub mod flight_mode;
pub mod gate;
pub mod ingest;
pub mod logs;
pub mod mavlink;
pub mod mc;
pub mod model;
pub mod nav_reference;
pub mod pipeline;
pub mod replay;
pub mod sample;
pub mod settings;
pub mod signal;
pub mod sim;
pub mod thrust_curve;
pub mod thrust_inputs;
pub mod units;
pub mod vertical_hold;
