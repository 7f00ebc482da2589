//! Simulation engine: lanes, the right-hand side, the integrator, metrics
//! and the backends behind the [`batch::BatchEvaluator`] trait.

pub mod batch;
pub(crate) mod comfort;
pub mod cpu;
pub mod dynamics;
pub(crate) mod error;
pub(crate) mod exponential;
pub mod gpu;
pub mod lane;
pub mod metrics;
pub mod open;
pub mod roundoff;
pub mod sampling;
pub mod state;
pub(crate) mod timeseries;

pub use batch::{BatchEvaluator, LaneResult};
pub use cpu::CpuBackend;
pub use error::EngineError;
pub use lane::Lane;
pub use metrics::Metrics;
