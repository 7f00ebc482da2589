//! Engine errors.

use thiserror::Error;

use crate::config::ConfigError;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum EngineError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("topology {topology}: {message}")]
    Network { topology: String, message: String },
    #[error("topology {topology}: network order {order} exceeds the supported maximum {max} internal states per corner")]
    NetworkOrder {
        topology: String,
        order: usize,
        max: usize,
    },
    #[error("road: {0}")]
    Road(String),
    #[error(transparent)]
    Gpu(#[from] crate::engine::gpu::GpuError),
    #[error("backend {backend} is not available: {reason}")]
    BackendUnavailable { backend: String, reason: String },
}
