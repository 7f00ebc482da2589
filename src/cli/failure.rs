//! The commands' error: a message and its exit status (0 success, 2 bad
//! input, 1 any other failure, 130 interrupted with a checkpoint written),
//! from every error type of the library by way of [`AppError::kind`].

use isdlab::app::{AppError, ErrorKind};

use super::shell::resume_command;

/// An error with its exit status.
pub struct Failure {
    pub code: u8,
    pub message: String,
}

impl Failure {
    pub fn input(message: impl Into<String>) -> Failure {
        Failure {
            code: 2,
            message: message.into(),
        }
    }

    /// Any other failure (status 1).
    pub fn failed(message: impl Into<String>) -> Failure {
        Failure {
            code: 1,
            message: message.into(),
        }
    }
}

impl From<AppError> for Failure {
    fn from(e: AppError) -> Failure {
        let kind = e.kind();
        let message = match kind {
            ErrorKind::Interrupted => format!("{e}; resume with:\n  {}", resume_command()),
            _ => e.to_string(),
        };
        Failure {
            code: kind.exit_status(),
            message,
        }
    }
}

/// Every library error reaches the command line as an [`AppError`].
macro_rules! by_way_of_app_error {
    ($($error:ty),*) => {$(
        impl From<$error> for Failure {
            fn from(e: $error) -> Failure {
                Failure::from(AppError::from(e))
            }
        }
    )*};
}

by_way_of_app_error!(
    isdlab::config::ConfigError,
    isdlab::engine::EngineError,
    isdlab::opt::OptError,
    isdlab::studies::scan::ScanError,
    isdlab::studies::ensemble::EnsembleError,
    isdlab::files::LockError,
    isdlab::files::WriteError
);
