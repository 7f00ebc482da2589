//! Studies: what a user asks isdlab for, built on the engine's backends.
//! Each returns its results as data (with their JSON and table forms);
//! [`crate::report`] writes them to files.
//!
//! * `simulate`: one lane end to end, with an optional time series;
//! * [`crosscheck`]: the GPU (f32) against the CPU reference (f64);
//! * `bench`: lane throughput of the backends side by side;
//! * `optimize`: the suspension problem for NSGA-II ([`crate::opt`]);
//! * [`networks`]: the topology search, every network an island, one batch
//!   per generation;
//! * [`scan`]: grids and lists of parameter sets, sharded and resumable;
//! * [`montecarlo`]: realisations over roads and uncertain parameters;
//! * [`ensemble`]: lanes × realisations → results, the Monte Carlo engine
//!   that simulate, scan and optimize share;
//! * [`liu2023`]: the reproduction of Liu et al. (2023), Tables 2 and 4,
//!   fishhook and spectra, beside the paper's values;
//! * `quarter_car`: the linear quarter-car by frequency response, an
//!   independent check of the full model.

pub(crate) mod bench;
pub(crate) mod confirm;
pub mod crosscheck;
pub(crate) mod design;
pub mod ensemble;
pub(crate) mod goals;
pub mod liu2023;
pub mod montecarlo;
pub mod networks;
pub(crate) mod optimize;
pub(crate) mod quarter_car;
pub mod scan;
pub(crate) mod shards;
pub(crate) mod simulate;
