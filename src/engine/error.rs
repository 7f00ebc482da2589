//! Engine errors.

use thiserror::Error;

pub(crate) use crate::engine::gpu::error::GpuError;
use crate::model::network::NetworkError;
use crate::model::road::RoadError;
use crate::validate::ConfigError;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum EngineError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("topology {topology}: {source}")]
    Network {
        topology: String,
        #[source]
        source: NetworkError,
    },
    #[error("topology {topology}: the realisation has non-finite coefficients")]
    NetworkNotFinite { topology: String },
    #[error("topology {topology}: network order {order} exceeds the supported maximum {max} internal states per corner")]
    NetworkOrder {
        topology: String,
        order: usize,
        max: usize,
    },
    #[error("road: {0}")]
    Road(#[from] RoadError),
    #[error(transparent)]
    Gpu(#[from] GpuError),
    #[error("backend {backend} is not available: {reason}")]
    BackendUnavailable { backend: String, reason: String },
    /// Stopped on request ([`crate::engine::BatchEvaluator::set_stop`])
    /// before the batch finished.
    #[error("the batch was stopped on request before it finished")]
    Interrupted,
}

impl EngineError {
    /// True for bad input (a value, a network, a road), false for a
    /// failure of the backend or the machine.
    pub(crate) fn is_bad_input(&self) -> bool {
        match self {
            EngineError::Config(_)
            | EngineError::Network { .. }
            | EngineError::NetworkNotFinite { .. }
            | EngineError::NetworkOrder { .. }
            | EngineError::Road(_) => true,
            EngineError::Gpu(_)
            | EngineError::BackendUnavailable { .. }
            | EngineError::Interrupted => false,
        }
    }

    /// True where the batch was stopped on request.
    pub(crate) fn is_interrupted(&self) -> bool {
        matches!(
            self,
            EngineError::Interrupted | EngineError::Gpu(GpuError::Interrupted)
        )
    }
}
