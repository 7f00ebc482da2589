//! What the commands share: the error with its exit status, backend
//! opening and progress bars.

use std::sync::Arc;

use isdlab::config::ConfigError;
use isdlab::engine::open::{open_backend, Announce, Backend};
use isdlab::engine::EngineError;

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

pub fn new_bar(label: &str) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(1);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{prefix} [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(label.to_string());
    Some(bar)
}

pub fn cpu_progress(label: &str) -> Option<isdlab::engine::cpu::LaneProgress> {
    let bar = new_bar(label)?;
    Some(Arc::new(move |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        if done == total {
            bar.finish_and_clear();
        }
    }))
}

pub fn gpu_progress(label: &str) -> Option<Box<dyn FnMut(isdlab::engine::gpu::Progress) + Send>> {
    let bar = new_bar(label)?;
    Some(Box::new(move |p: isdlab::engine::gpu::Progress| {
        bar.set_length(p.lane_steps_total);
        bar.set_position(p.lane_steps_done);
        if p.lane_steps_done >= p.lane_steps_total {
            bar.finish_and_clear();
        }
    }))
}

/// Opens `cpu`, `gpu` or `auto` (see `isdlab::engine::open`) for batches of
/// about `batch_lanes` lanes; `auto` says what it chose on stderr.
pub fn open(name: &str, threads: Option<usize>, batch_lanes: usize) -> Result<Backend, Failure> {
    let announce: Announce = Box::new(|line: &str| eprintln!("isdlab: {line}"));
    open_backend(name, threads, Some(announce), batch_lanes).map_err(|e| match e {
        EngineError::Gpu(g) => Failure {
            code: 1,
            message: format!("--backend {name}: {g}"),
        },
        other => Failure::from(other),
    })
}

/// Shows progress bars on stderr (only when it is a terminal).
pub fn show_progress(backend: &mut Backend, label: &str) {
    backend.set_progress(cpu_progress(label), gpu_progress(label));
}

impl From<isdlab::opt::OptError> for Failure {
    fn from(e: isdlab::opt::OptError) -> Failure {
        use isdlab::opt::OptError;
        let code = match &e {
            OptError::Setting { .. } | OptError::Checkpoint { .. } => 2,
            OptError::Engine(inner) => Failure::from(inner.clone()).code,
            OptError::Io { .. }
            | OptError::Write(_)
            | OptError::Serialize(_)
            | OptError::EvaluationCount { .. } => 1,
        };
        Failure {
            code,
            message: e.to_string(),
        }
    }
}

pub fn generation_bar(quiet: bool) -> Option<Box<dyn FnMut(usize, usize)>> {
    if quiet {
        return None;
    }
    let bar = new_bar("optimize")?;
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{prefix} generation {pos}/{len} [{bar:40}] {elapsed_precise} eta {eta}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    Some(Box::new(move |g: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(g as u64);
        if g >= total {
            bar.finish_and_clear();
        }
    }))
}
