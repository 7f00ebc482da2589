//! GPU errors: each failure of the device, the driver or a batch's size is
//! a variant of its own, never a panic or a hang.

use thiserror::Error;

/// What can go wrong on the GPU.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum GpuError {
    #[error("no GPU adapter found{0}")]
    NoAdapter(String),
    #[error("requesting a device from {adapter}: {message}")]
    RequestDevice { adapter: String, message: String },
    #[error("shader compilation failed: {0}")]
    Shader(String),
    #[error("GPU validation error: {0}")]
    Validation(String),
    #[error("the GPU device was lost: {0}")]
    DeviceLost(String),
    #[error("GPU did not finish a submission within {timeout_s} s")]
    Timeout { timeout_s: f64 },
    #[error("reading results back: {0}")]
    Readback(String),
    #[error("batch too large: {0}")]
    TooLarge(String),
    #[error("the batch was stopped on request before it finished")]
    Interrupted,
}
