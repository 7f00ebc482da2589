//! isdlab: batched simulation of a 14-DOF vehicle with inerter-spring-damper
//! (ISD) suspensions, Magic Formula tires and ISO 8608 roads, for
//! optimisation, scans and Monte Carlo studies.
//!
//! Data flows one way: [`config::Config`] → [`model`] → lanes
//! ([`engine::Lane`]) → a backend ([`engine::BatchEvaluator`]) → metrics
//! per lane → [`report`] writers.

// Index loops are kept on purpose: the model code mirrors the WGSL shaders
// loop for loop, so the two can be read side by side.
#![allow(clippy::needless_range_loop, clippy::manual_memcpy)]

pub mod config;
pub mod dsp;
pub mod engine;
pub mod files;
pub mod hash;
pub mod json;
pub mod model;
pub mod opt;
pub mod report;
pub mod studies;
pub mod validate;

pub use config::Config;
pub use engine::{BatchEvaluator, CpuBackend, Lane, LaneResult, Metrics};
