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
//! * [`reproduce`]: the seed study's tables on many roads.
//! * [`mod@bench`]: lane-steps per second of a backend, in one report.
//! * [`crosscheck`]: the GPU's f32 kernel against the f64 reference.
//! * [`inspect`]: the configuration, one network, or every network of a
//!   budget, as text, JSON or CSV, without running anything.

pub mod bench;
pub mod crosscheck;
pub mod inspect;
pub mod merge;
pub mod optimize;
pub mod reproduce;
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
    /// Anything else that failed (exit status 1): the message says what.
    #[error("{0}")]
    Failed(String),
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

/// What kind of failure an error is: the command line's exit status
/// ([`ErrorKind::exit_status`]) follows it, and so can a caller's own
/// handling (a bad value is the caller's to fix; a failure is not).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// Bad input: a value out of range, an unknown name, an unreadable
    /// or inconsistent file, a directory another run holds.
    BadInput,
    /// The machine or a backend failed (I/O, the GPU).
    Failed,
    /// Stopped on request, its checkpoint written: `--resume` continues.
    Interrupted,
}

impl ErrorKind {
    /// 2 for bad input, 1 for a failure, 130 for an interruption (as a
    /// shell reports SIGINT).
    pub fn exit_status(self) -> u8 {
        match self {
            ErrorKind::BadInput => 2,
            ErrorKind::Failed => 1,
            ErrorKind::Interrupted => 130,
        }
    }
}

impl AppError {
    pub fn kind(&self) -> ErrorKind {
        use ErrorKind::*;
        let input = |bad: bool| if bad { BadInput } else { Failed };
        match self {
            AppError::Input(_) | AppError::Config(_) => BadInput,
            AppError::Failed(_) | AppError::Write(_) => Failed,
            AppError::Engine(e) if e.is_interrupted() => Interrupted,
            AppError::Engine(e) => input(e.is_bad_input()),
            AppError::Opt(e) => match e {
                OptError::Setting { .. } | OptError::Checkpoint { .. } => BadInput,
                OptError::Engine(inner) if inner.is_interrupted() => Interrupted,
                OptError::Engine(inner) => input(inner.is_bad_input()),
                OptError::Interrupted { .. } => Interrupted,
                OptError::Io { .. }
                | OptError::Write(_)
                | OptError::Serialize(_)
                | OptError::EvaluationCount { .. } => Failed,
            },
            AppError::Scan(ScanError::Interrupted { .. }) => Interrupted,
            AppError::Scan(e) => input(e.is_bad_input()),
            AppError::Lock(e) => input(matches!(
                e,
                LockError::Held { .. } | LockError::NotALock { .. } | LockError::InTheWay { .. }
            )),
        }
    }
}

/// Checks a CPU thread count (`--threads`): 1 to 4 × the cores
/// available.
pub(crate) fn check_threads(threads: Option<usize>) -> Result<(), AppError> {
    let cores = crate::engine::open::available_cpus();
    match threads {
        Some(t) if t == 0 || t > 4 * cores => Err(AppError::Input(format!(
            "--threads {t} is out of range: allowed 1 to {} (4 × the {cores} cores)",
            4 * cores
        ))),
        _ => Ok(()),
    }
}

/// Takes the output directory `dir` for a command: a second isdlab
/// writing it at the same time is refused (bad input, its pid named), so
/// is anything planted where a result file goes. `resume` is the
/// checkpoint a `--resume` continues from: a resume of a directory that
/// does not exist takes nothing (and creates nothing; the resume itself
/// refuses it), and one that cannot be written (a read-only file system)
/// is refused naming the checkpoint.
pub fn take_out(
    dir: &std::path::Path,
    resume: Option<&std::path::Path>,
) -> Result<Option<crate::files::DirLock>, AppError> {
    if resume.is_some() && !dir.is_dir() {
        return Ok(None);
    }
    match crate::files::DirLock::acquire(dir) {
        Ok(lock) => Ok(Some(lock)),
        Err(LockError::Io { source, .. }) if resume.is_some() => Err(AppError::Failed(format!(
            "--resume: {} cannot be written ({source}), so the run cannot continue from its checkpoint {}; copy the directory somewhere writable and resume there",
            dir.display(),
            resume.map(|p| p.display().to_string()).unwrap_or_default()
        ))),
        Err(e) => Err(e.into()),
    }
}

/// An output directory taken for a run that writes it only when it
/// ends (`simulate --out`): a run that fails leaves nothing, not even a
/// directory it created ([`FreshOut::abandon`]).
pub struct FreshOut {
    _lock: Option<crate::files::DirLock>,
    created: Option<std::path::PathBuf>,
}

/// Takes `dir` (if any) before anything is computed: a second writer, or
/// something planted where a result file goes, is refused at once.
pub fn take_fresh(dir: Option<&std::path::Path>) -> Result<FreshOut, AppError> {
    let created = dir.filter(|d| !d.exists()).map(|d| d.to_path_buf());
    let lock = match dir {
        Some(d) => take_out(d, None)?,
        None => None,
    };
    Ok(FreshOut {
        _lock: lock,
        created,
    })
}

impl FreshOut {
    /// Releases the directory after a failed run, removing it if the
    /// run created it (and it holds nothing else).
    pub fn abandon(self) {
        let created = self.created.clone();
        drop(self);
        if let Some(dir) = created {
            let _ = std::fs::remove_dir(dir);
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Each error reaches the exit status its kind promises: bad input 2
    /// (through every wrapper), a failure 1, an interruption 130.
    #[test]
    fn every_error_has_the_kind_and_exit_status_of_its_cause() {
        let io = || std::io::Error::other("disk");
        let engine_input = EngineError::Config(ConfigError::Invalid {
            field: "f".into(),
            message: "m".into(),
        });
        let engine_failed = EngineError::BackendUnavailable {
            backend: "gpu".into(),
            reason: "none".into(),
        };
        let cases: Vec<(AppError, ErrorKind, u8)> = vec![
            (AppError::Input("x".into()), ErrorKind::BadInput, 2),
            (AppError::Failed("x".into()), ErrorKind::Failed, 1),
            (
                AppError::Engine(engine_input.clone()),
                ErrorKind::BadInput,
                2,
            ),
            (
                AppError::Engine(engine_failed.clone()),
                ErrorKind::Failed,
                1,
            ),
            (
                AppError::Opt(OptError::Engine(engine_input)),
                ErrorKind::BadInput,
                2,
            ),
            (
                AppError::Opt(OptError::Engine(engine_failed)),
                ErrorKind::Failed,
                1,
            ),
            (
                AppError::Opt(OptError::Interrupted {
                    generation: 3,
                    generations: 10,
                }),
                ErrorKind::Interrupted,
                130,
            ),
            (
                AppError::Scan(ScanError::Interrupted { done: 1, total: 2 }),
                ErrorKind::Interrupted,
                130,
            ),
            (
                AppError::Lock(LockError::Held {
                    dir: "d".into(),
                    holder: " 1".into(),
                }),
                ErrorKind::BadInput,
                2,
            ),
            (
                AppError::Lock(LockError::Io {
                    dir: "d".into(),
                    source: io(),
                }),
                ErrorKind::Failed,
                1,
            ),
        ];
        for (e, kind, status) in cases {
            assert_eq!(e.kind(), kind, "{e}");
            assert_eq!(e.kind().exit_status(), status, "{e}");
        }
    }
}
