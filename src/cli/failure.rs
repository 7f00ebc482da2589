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

/// The backend as run.json's context records it: `{"backend": "cpu"}` or
/// `{"backend": "gpu", "adapter": …}`.
pub fn backend_context(backend: &Backend) -> serde_json::Value {
    match backend.adapter() {
        None => serde_json::json!({"backend": "cpu"}),
        Some(a) => serde_json::json!({"backend": "gpu", "adapter": a}),
    }
}

/// The configuration and Monte Carlo set of the suspension problem from
/// optimize's arguments (`--topology` and `--networks` alike).
pub fn suspension_setup(
    args: &super::args::OptimizeArgs,
) -> Result<
    (
        isdlab::config::Config,
        isdlab::studies::montecarlo::MonteCarlo,
    ),
    Failure,
> {
    let overrides = isdlab::config::Overrides {
        maneuver: args.maneuver.clone(),
        road_seed: args.road_seed,
        ..args.model.overrides()
    };
    let config = isdlab::config::Config::load(args.config.as_deref(), &overrides)?;
    config.validate()?;
    let mc = super::scan::monte_carlo(
        args.roads,
        &args.perturb,
        args.perturb_seed,
        config.road.seed,
    )?;
    Ok((config, mc))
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

/// A flag that Ctrl-C (SIGINT) sets: long commands stop after their
/// current batch or generation, write their checkpoint and say how to
/// resume. A second Ctrl-C ends the process at once.
pub fn interrupt_flag() -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::{Arc, OnceLock};
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        let _ = ctrlc::set_handler(move || {
            if f.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
            eprintln!(
                "isdlab: interrupted; stopping after the current batch (Ctrl-C again to quit now)"
            );
        });
        flag
    })
    .clone()
}

/// The command line that resumes this run: the arguments as given, with
/// `--resume` added.
pub fn resume_command() -> String {
    let mut args: Vec<String> = std::env::args_os()
        .map(|a| a.to_string_lossy().to_string())
        .collect();
    if !args.iter().any(|a| a == "--resume") {
        args.push("--resume".into());
    }
    args.iter()
        .map(|a| super::scan::shell_quote(a))
        .collect::<Vec<_>>()
        .join(" ")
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
