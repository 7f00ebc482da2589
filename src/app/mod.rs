//! The commands' work that is more than one study and its report, as
//! library functions with a typed request and outcome: the binary parses
//! its arguments into a request, calls one function and prints what it
//! returns, so a script or the Python package does the same without the
//! command line.
//!
//! * [`simulate`]: one run, or a Monte Carlo set, of a configuration or
//!   a design file.
//! * [`optimize`]: NSGA-II on a benchmark or the suspension problem.
//! * [`scan`]: parameter grids and point lists over topologies.
//! * [`search`]: the topology search over the networks of a budget.
//! * [`merge`]: the shards of a scan or a network search put back
//!   together.
//! * [`slurm`]: a Slurm job-array script over the shards of a scan or a
//!   network search.

pub mod merge;
pub mod optimize;
pub mod scan;
pub mod search;
pub mod simulate;
pub mod slurm;

use crate::config::ConfigError;
use crate::engine::EngineError;
use crate::files::{LockError, WriteError};
use crate::opt::OptError;
use crate::studies::scan::ScanError;

/// Why a command's work could not be done.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    /// Bad input: the message names the flag or field, the value and
    /// what is allowed (exit status 2 on the command line).
    #[error("{0}")]
    Input(String),
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Engine(#[from] EngineError),
    #[error(transparent)]
    Opt(#[from] OptError),
    #[error(transparent)]
    Scan(#[from] ScanError),
    #[error(transparent)]
    Lock(#[from] LockError),
    #[error(transparent)]
    Write(#[from] WriteError),
}

impl From<crate::studies::ensemble::EnsembleError> for AppError {
    fn from(e: crate::studies::ensemble::EnsembleError) -> AppError {
        use crate::studies::ensemble::EnsembleError;
        match e {
            EnsembleError::Config(c) => AppError::Config(c),
            EnsembleError::Engine(e) => AppError::Engine(e),
        }
    }
}
