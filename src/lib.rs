//! massest: in-flight mass estimation of a multicopter from IMU data and
//! the pilot's commands, after Ho, Linder, Hendeby and Enqvist, "Mass
//! estimation of a quadcopter using IMU data", ICUAS 2017.
//!
//! Layers, bottom up (nothing imports upward): [`model`], [`drag_law`],
//! [`signal`], [`sample`] and [`error`]; the estimators in [`estimate`];
//! the pipeline's parts in [`decide`], which [`pipeline`] runs; the
//! simulator [`sim`] and the Monte Carlo [`mc`].

#![forbid(unsafe_code)]

pub mod calibrate;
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
pub mod gate;
pub mod ingest;
pub mod logs;
pub mod mavlink;
pub mod mc;
pub mod model;
pub mod pipeline;
pub mod replay;
pub mod sample;
pub mod settings;
pub mod signal;
pub mod sim;
pub mod units;
