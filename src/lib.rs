//! isdlab: batched simulation of a 14-DOF vehicle with inerter-spring-damper
//! (ISD) suspensions, Magic Formula tires and ISO 8608 roads, for
//! optimisation, scans and Monte Carlo studies.
//!
//! Data flows one way: [`config::Config`] → [`model`] → lanes
//! ([`engine::Lane`]) → a backend ([`engine::BatchEvaluator`]) → metrics
//! per lane → [`report`] writers. The studies ([`studies`]) sit on top:
//! [`studies::ensemble`] runs lanes on every realisation of a Monte Carlo
//! set, and simulate, scan and optimize go through it.
//!
//! # The front door
//!
//! What a program (or the Python package) needs, the rest being the
//! machinery behind it:
//!
//! * the run's configuration: [`Config`] (`Config::load(file, &overrides)`),
//!   [`config::Overrides`] (the flags' values, typed),
//!   [`config::parse_assignments`] (`kf=20000,cf=1500`);
//! * networks: [`model::network::resolve`] (a preset or an expression such
//!   as `K | b - (k | c)`) giving a [`model::network::Topology`]; their
//!   values, [`config::SuspensionParams`], one map keyed by axle, element
//!   kind and index, read and written by parameter name (`kf`, `b2r`);
//! * a batch: [`Lane`]s evaluated by a [`BatchEvaluator`], the f64
//!   reference [`CpuBackend`] or the GPU through
//!   [`engine::open::open_backend`] ([`engine::open::BackendKind`]), each
//!   lane's [`LaneResult`] and [`Metrics`], whose schema
//!   ([`engine::metrics::METRICS`]) gives each metric's unit, label, kind,
//!   direction and cross-check tolerance;
//! * the commands' work, each a typed request and outcome in [`app`]:
//!   [`app::simulate`], [`app::scan`], [`app::optimize`], [`app::search`],
//!   [`app::merge`], [`app::slurm`], [`app::bench`], [`app::crosscheck`],
//!   [`app::reproduce`] and [`app::inspect`] (the configuration, a
//!   network, the networks of a budget); `isdlab optimize`'s problem for
//!   a caller's own optimiser (`app::optimize::suspension_problem`, an
//!   [`opt::Problem`]); a Monte Carlo set
//!   ([`studies::montecarlo::MonteCarlo`]);
//! * errors: every function of [`app`] returns an [`app::AppError`], whose
//!   [`app::AppError::kind`] says whether it was bad input, a failure or an
//!   interruption (the command line's exit status 2, 1 or 130);
//! * designs: [`report::design::ResultDir`] (the designs of a result
//!   directory; a design file is re-run by [`app::simulate`]);
//! * result directories: [`files::verify`] (what `isdlab check` prints).
//!
//! The tests of the machinery (networks, roads, the physics, both
//! backends, the crosscheck, NSGA-II, the Liu et al. (2023) study) are the
//! library's unit tests (`src/tests`); tests/ runs the binary.
//!
//! # Example
//!
//! A batch of three lanes on the CPU reference (f64): the passive
//! suspension and the paper's L4 network with two inerter values, in a
//! short step-steer-brake on road seed 1, and their RMS roll acceleration.
//! The GPU backend ([`engine::gpu::GpuBackend`]) takes the same call.
//!
//! ```
//! use std::sync::Arc;
//! use isdlab::model::network::resolve;
//! use isdlab::{BatchEvaluator, Config, CpuBackend, Lane};
//!
//! let mut config = Config::default();
//! config.maneuver.duration_s = Some(1.0); // s
//! config.validate()?;
//! let lane = |name: &str, inerter_kg: f64| -> Result<Lane, Box<dyn std::error::Error>> {
//!     let mut params = config.suspension;
//!     params.set("bf", inerter_kg)?; // kg, by parameter name
//!     params.set("br", inerter_kg)?;
//!     Ok(Lane { topology: Arc::new(resolve(name)?), params, road_seed: 1 })
//! };
//! let lanes = [lane("passive", 0.0)?, lane("L4", 300.0)?, lane("L4", 600.0)?];
//! let results = CpuBackend::new().evaluate(&config, &lanes)?;
//! assert_eq!(results.len(), 3);
//! for (lane, r) in lanes.iter().zip(&results) {
//!     assert!(!r.diverged);
//!     let roll = r.metrics.get("roll_acc_rms").unwrap(); // rad/s²
//!     assert!(roll.is_finite() && roll > 0.0);
//!     println!("{} b = {} kg: roll acceleration RMS {roll:.4} rad/s²",
//!              lane.topology.name, lane.params.get("bf").unwrap());
//! }
//! // The inerter changes L4's response: the two values differ.
//! let roll = |i: usize| results[i].metrics.get("roll_acc_rms").unwrap();
//! assert!((roll(1) - roll(2)).abs() > 1e-6 * roll(1));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

// Index loops are kept on purpose: the model code mirrors the WGSL shaders
// loop for loop, so the two can be read side by side.
#![allow(clippy::needless_range_loop, clippy::manual_memcpy)]

pub mod app;
pub mod config;
pub(crate) mod dsp;
pub mod engine;
pub mod files;
pub(crate) mod hash;
pub(crate) mod json;
pub mod model;
pub mod opt;
pub mod report;
pub mod studies;
pub mod validate;

pub use config::Config;
pub use engine::{BatchEvaluator, CpuBackend, Lane, LaneResult, Metrics};

#[cfg(test)]
mod tests;
