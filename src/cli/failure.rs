//! The commands' error: a message and its exit status (0 success, 2 bad
//! input, 1 any other failure, 130 interrupted with a checkpoint written),
//! from every error type of the library.

use isdlab::config::ConfigError;
use isdlab::engine::EngineError;
use isdlab::studies::ensemble::EnsembleError;
use isdlab::studies::scan::ScanError;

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
}

impl From<ConfigError> for Failure {
    fn from(e: ConfigError) -> Failure {
        Failure::input(e.to_string())
    }
}

impl From<EngineError> for Failure {
    fn from(e: EngineError) -> Failure {
        let code = match e {
            EngineError::Config(_)
            | EngineError::Network { .. }
            | EngineError::NetworkNotFinite { .. }
            | EngineError::NetworkOrder { .. }
            | EngineError::Road(_) => 2,
            EngineError::BackendUnavailable { .. } | EngineError::Gpu(_) => 1,
        };
        Failure {
            code,
            message: e.to_string(),
        }
    }
}

impl From<isdlab::opt::OptError> for Failure {
    fn from(e: isdlab::opt::OptError) -> Failure {
        use isdlab::opt::OptError;
        let code = match &e {
            OptError::Setting { .. } | OptError::Checkpoint { .. } => 2,
            OptError::Engine(inner) => Failure::from(inner.clone()).code,
            OptError::Interrupted { .. } => 130,
            OptError::Io { .. }
            | OptError::Write(_)
            | OptError::Serialize(_)
            | OptError::EvaluationCount { .. } => 1,
        };
        let message = match &e {
            OptError::Interrupted { .. } => format!("{e}; resume with:\n  {}", resume_command()),
            _ => e.to_string(),
        };
        Failure { code, message }
    }
}

impl From<ScanError> for Failure {
    fn from(e: ScanError) -> Failure {
        match e {
            ScanError::Interrupted { .. } => Failure {
                code: 130,
                message: format!("{e}; resume with:\n  {}", resume_command()),
            },
            e => Failure {
                code: if e.is_bad_input() { 2 } else { 1 },
                message: e.to_string(),
            },
        }
    }
}

impl From<EnsembleError> for Failure {
    fn from(e: EnsembleError) -> Failure {
        match e {
            EnsembleError::Config(c) => Failure::from(c),
            EnsembleError::Engine(e) => Failure::from(e),
        }
    }
}

impl From<isdlab::files::LockError> for Failure {
    fn from(e: isdlab::files::LockError) -> Failure {
        let code = match e {
            isdlab::files::LockError::Held { .. }
            | isdlab::files::LockError::NotALock { .. }
            | isdlab::files::LockError::InTheWay { .. } => 2,
            isdlab::files::LockError::Io { .. } | isdlab::files::LockError::Unsettled(_) => 1,
        };
        Failure {
            code,
            message: e.to_string(),
        }
    }
}

impl From<isdlab::files::WriteError> for Failure {
    fn from(e: isdlab::files::WriteError) -> Failure {
        Failure {
            code: 1,
            message: e.to_string(),
        }
    }
}

impl From<isdlab::app::AppError> for Failure {
    fn from(e: isdlab::app::AppError) -> Failure {
        use isdlab::app::AppError;
        match e {
            AppError::Input(m) => Failure::input(m),
            AppError::Config(e) => e.into(),
            AppError::Engine(e) => e.into(),
            AppError::Opt(e) => e.into(),
            AppError::Scan(e) => e.into(),
            AppError::Lock(e) => e.into(),
            AppError::Write(e) => e.into(),
        }
    }
}
