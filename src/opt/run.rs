//! A whole optimisation run: a checkpoint after every generation and
//! `--resume`. The result files are written by
//! [`crate::report::optimize::write_results`].

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::nsga2::{Nsga2, RunState, Settings};
use super::{OptError, Problem};
use crate::files::write_atomic;

/// What a run needs besides the problem.
pub struct RunRequest {
    pub settings: Settings,
    pub reference_point: Vec<f64>,
    pub out: PathBuf,
    pub resume: bool,
    /// Extra fields for run.json (backend, topology, …).
    pub context: serde_json::Value,
    /// Called after every generation with (generation, generations).
    pub progress: Option<Box<dyn FnMut(usize, usize)>>,
}

/// Names the file of an I/O error.
pub(crate) fn io(path: &Path) -> impl Fn(std::io::Error) -> OptError + '_ {
    move |source| OptError::Io {
        path: path.display().to_string(),
        source,
    }
}

pub(crate) fn write(path: &Path, text: &str) -> Result<(), OptError> {
    write_atomic(path, text.as_bytes()).map_err(io(path))
}

/// Reads a checkpoint and checks that it belongs to this problem and these
/// settings (only the number of generations may change).
pub fn load_checkpoint(
    path: &Path,
    problem: &dyn Problem,
    settings: &Settings,
) -> Result<RunState, OptError> {
    let text = std::fs::read_to_string(path).map_err(|e| OptError::Checkpoint {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    let mut state: RunState = serde_json::from_str(&text).map_err(|e| OptError::Checkpoint {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    if state.problem != problem.name() {
        return Err(OptError::Checkpoint {
            path: path.display().to_string(),
            message: format!(
                "it belongs to problem '{}', not '{}'",
                state.problem,
                problem.name()
            ),
        });
    }
    if state.fingerprint != problem.fingerprint() {
        return Err(OptError::Checkpoint {
            path: path.display().to_string(),
            message: "it was written for another configuration, road seed, manoeuvre or backend; resume with the original settings".into(),
        });
    }
    let mut want = settings.clone();
    want.generations = state.settings.generations;
    if want != state.settings {
        return Err(OptError::Checkpoint {
            path: path.display().to_string(),
            message: format!(
                "its settings differ from this run's (only --gens may change): {:?}",
                state.settings
            ),
        });
    }
    state.settings.generations = settings.generations;
    Ok(state)
}

/// A finished run.
pub struct RunOutcome {
    pub state: RunState,
    /// Wall time of this invocation (a resumed run counts from the resume), s.
    pub wall_time_s: f64,
}

/// Runs (or resumes) the optimisation, checkpointing after every
/// generation into `req.out`.
pub fn run_optimization(
    problem: &mut dyn Problem,
    req: &mut RunRequest,
) -> Result<RunOutcome, OptError> {
    req.settings.validate()?;
    std::fs::create_dir_all(&req.out).map_err(io(&req.out))?;
    let checkpoint = req.out.join("checkpoint.json");
    let start = Instant::now();
    let mut nsga = if req.resume {
        Nsga2::resume(load_checkpoint(&checkpoint, problem, &req.settings)?)?
    } else {
        Nsga2::start(problem, req.settings.clone(), req.reference_point.clone())?
    };
    let save = |state: &RunState| -> Result<(), OptError> {
        let text = serde_json::to_string(state)?;
        write(&checkpoint, &text)
    };
    save(&nsga.state)?;
    if let Some(p) = req.progress.as_mut() {
        p(nsga.state.generation, nsga.state.settings.generations);
    }
    while !nsga.finished() {
        nsga.step(problem)?;
        save(&nsga.state)?;
        if let Some(p) = req.progress.as_mut() {
            p(nsga.state.generation, nsga.state.settings.generations);
        }
    }
    Ok(RunOutcome {
        state: nsga.state,
        wall_time_s: start.elapsed().as_secs_f64(),
    })
}
