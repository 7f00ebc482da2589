//! A whole optimisation run: a checkpoint after every generation and
//! `--resume`. The result files are written by
//! `crate::report::optimize::write_results`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::nsga2::{Individual, Nsga2, RunState, Settings};
use super::{OptError, Problem};
use crate::files::write_atomic;
use crate::hash::fnv1a;

/// What a run needs besides the problem.
pub(crate) struct RunRequest {
    pub settings: Settings,
    pub reference_point: Vec<f64>,
    pub out: PathBuf,
    pub resume: bool,
    /// Extra fields for run.json (backend, topology, …).
    pub context: serde_json::Value,
    /// Called after every generation with (generation, generations).
    pub progress: Option<Box<dyn FnMut(usize, usize)>>,
    /// Set (e.g. by Ctrl-C) to stop after the current generation, once its
    /// checkpoint is written: the run then ends with
    /// [`OptError::Interrupted`].
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

/// Names the file of an I/O error.
pub(crate) fn io(path: &Path) -> impl Fn(std::io::Error) -> OptError + '_ {
    move |source| OptError::Io {
        path: path.display().to_string(),
        source,
    }
}

fn write(path: &Path, text: &str) -> Result<(), OptError> {
    write_atomic(path, text.as_bytes()).map_err(io(path))
}

/// The checkpoint of a finished run, one file of its result set: what a
/// `--resume` with more generations extends.
pub(crate) const CHECKPOINT: &str = "checkpoint.json";

/// The checkpoint of a run in progress (or interrupted), rewritten after
/// every generation; the run's result set replaces it by
/// [`CHECKPOINT`]. Kept apart so that a new run into a directory leaves
/// the earlier run's set whole until its own is complete.
pub(crate) const CHECKPOINT_PARTIAL: &str = "checkpoint.partial.json";

/// The checkpoint `--resume` continues from in `out`: an unfinished run's
/// (`CHECKPOINT_PARTIAL`) where there is one, else a finished run's.
pub fn resume_checkpoint(out: &Path) -> PathBuf {
    let partial = out.join(CHECKPOINT_PARTIAL);
    if std::fs::symlink_metadata(&partial).is_ok() {
        partial
    } else {
        out.join(CHECKPOINT)
    }
}

/// The checksum of a state: its JSON with the checksum field empty.
pub(crate) fn checksum(state: &RunState) -> String {
    let mut s = state.clone();
    s.checksum = String::new();
    format!(
        "{:016x}",
        fnv1a(&serde_json::to_string(&s).unwrap_or_default())
    )
}

/// The checkpoint's JSON, its checksum filled in.
pub fn checkpoint_json(state: &RunState) -> Result<String, OptError> {
    let mut s = state.clone();
    s.checksum = checksum(state);
    Ok(serde_json::to_string(&s)?)
}

/// Reads a checkpoint and checks, before anything is written, that it is
/// whole (its checksum) and belongs to this problem and these settings
/// (only the number of generations may grow), and that its contents are
/// those of a run of this problem: population size, vector lengths, finite
/// values within the bounds, generation, evaluations, reference point and
/// history.
pub fn load_checkpoint(
    path: &Path,
    problem: &dyn Problem,
    settings: &Settings,
) -> Result<RunState, OptError> {
    let fail = |message: String| OptError::Checkpoint {
        path: path.display().to_string(),
        message,
    };
    let text = crate::files::read_text(path).map_err(|e| fail(e.to_string()))?;
    let mut state: RunState = serde_json::from_str(&text).map_err(|e| fail(e.to_string()))?;
    // A checkpoint without a checksum (an earlier release's format) could
    // have been edited unseen: it is refused like a wrong one.
    if state.checksum != checksum(&state) {
        return Err(fail(format!(
            "its checksum {} does not match its contents ({}): the file was changed or cut short",
            if state.checksum.is_empty() {
                "(none)"
            } else {
                &state.checksum
            },
            checksum(&state)
        )));
    }
    if state.problem != problem.name() {
        return Err(fail(format!(
            "it belongs to problem '{}', not '{}'",
            state.problem,
            problem.name()
        )));
    }
    if state.fingerprint != problem.fingerprint() {
        return Err(fail("it was written for another configuration, road seed, manoeuvre or backend; resume with the original settings".into()));
    }
    let mut want = settings.clone();
    want.generations = state.settings.generations;
    if want != state.settings {
        return Err(fail(format!(
            "its settings differ from this run's (only --gens may change): {}; resume with the checkpoint's values",
            settings_differences(&state.settings, settings).join("; ")
        )));
    }
    check_contents(&state, problem, settings).map_err(fail)?;
    state.settings.generations = settings.generations;
    Ok(state)
}

/// The settings in which `run` differs from the checkpoint's `saved`
/// (generations aside), each as `--flag: checkpoint X, this run Y` (the
/// flag the user types, where there is one).
fn settings_differences(saved: &Settings, run: &Settings) -> Vec<String> {
    let mut out = Vec::new();
    let mut diff = |flag: &str, a: String, b: String| {
        if a != b {
            out.push(format!("{flag}: checkpoint {a}, this run {b}"));
        }
    };
    diff(
        "--pop",
        saved.pop_size.to_string(),
        run.pop_size.to_string(),
    );
    diff("--seed", saved.seed.to_string(), run.seed.to_string());
    diff(
        "--sbx-eta",
        saved.sbx_eta.to_string(),
        run.sbx_eta.to_string(),
    );
    diff(
        "--sbx-prob",
        saved.sbx_prob.to_string(),
        run.sbx_prob.to_string(),
    );
    diff(
        "crossover per-variable probability",
        saved.sbx_prob_var.to_string(),
        run.sbx_prob_var.to_string(),
    );
    diff(
        "crossover exchange probability",
        saved.sbx_prob_exch.to_string(),
        run.sbx_prob_exch.to_string(),
    );
    diff("--pm-eta", saved.pm_eta.to_string(), run.pm_eta.to_string());
    diff(
        "mutation probability",
        saved.pm_prob.to_string(),
        run.pm_prob.to_string(),
    );
    let opt = |v: Option<f64>| {
        v.map(|x| x.to_string())
            .unwrap_or_else(|| "min(0.5, 1/n)".into())
    };
    diff(
        "--pm-prob-var",
        opt(saved.pm_prob_var),
        opt(run.pm_prob_var),
    );
    diff(
        "duplicate elimination",
        saved.eliminate_duplicates.to_string(),
        run.eliminate_duplicates.to_string(),
    );
    out
}

/// The checks of [`load_checkpoint`] on a state's contents: its counts,
/// every individual, the reference point, the history and the generator.
fn check_contents(
    state: &RunState,
    problem: &dyn Problem,
    settings: &Settings,
) -> Result<(), String> {
    let g = state.generation;
    if g < 1 || g > settings.generations {
        return Err(format!(
            "it is at generation {g}; --gens {} must be at least that (and a run starts at generation 1)",
            settings.generations
        ));
    }
    let pop = state.settings.pop_size;
    if state.population.len() != pop {
        return Err(format!(
            "it holds {} individuals for a population of {pop}",
            state.population.len()
        ));
    }
    if state.evaluations < pop || state.evaluations > pop.saturating_mul(g) {
        return Err(format!(
            "it counts {} evaluations; generation {g} of a population of {pop} has between {pop} and {}",
            state.evaluations,
            pop.saturating_mul(g)
        ));
    }
    for (i, ind) in state.population.iter().enumerate() {
        check_individual(i, ind, problem)?;
    }
    let nf = problem.obj_names().len();
    if state.reference_point.len() != nf || state.reference_point.iter().any(|x| !x.is_finite()) {
        return Err(format!(
            "its reference point {:?} is not {nf} finite values",
            state.reference_point
        ));
    }
    if state.history.len() != g {
        return Err(format!(
            "its history has {} rows for generation {g}",
            state.history.len()
        ));
    }
    for (k, row) in state.history.iter().enumerate() {
        let ok_hv = row.hypervolume.is_none_or(|h| h.is_finite() && h >= 0.0);
        if row.generation != k + 1 || row.feasible > pop || !ok_hv {
            return Err(format!(
                "history row {} is not generation {}'s",
                k + 1,
                k + 1
            ));
        }
    }
    if state.rng_word_pos.parse::<u128>().is_err() {
        return Err(format!(
            "rng_word_pos '{}' is not a number",
            state.rng_word_pos
        ));
    }
    Ok(())
}

/// One individual of a checkpoint: its sizes, its variables inside the
/// bounds, finite objectives and a violation that is its constraints'.
fn check_individual(i: usize, ind: &Individual, problem: &dyn Problem) -> Result<(), String> {
    let (lo, hi) = problem.bounds();
    let (nv, nf, ng, ne) = (
        lo.len(),
        problem.obj_names().len(),
        problem.n_constr(),
        problem.extra_names().len(),
    );
    // Objectives of a diverged point are 1e9.
    const LIMIT: f64 = 1e15;
    let lens = (ind.x.len(), ind.f.len(), ind.g.len(), ind.extra.len());
    if lens != (nv, nf, ng, ne) {
        return Err(format!(
            "individual {i} has {} variables, {} objectives, {} constraints and {} extra values; the problem has {nv}, {nf}, {ng} and {ne}",
            lens.0, lens.1, lens.2, lens.3
        ));
    }
    for (k, x) in ind.x.iter().enumerate() {
        let slack = 1e-9 * (hi[k] - lo[k]).abs().max(1.0);
        if !x.is_finite() || *x < lo[k] - slack || *x > hi[k] + slack {
            return Err(format!(
                "individual {i}: variable {k} = {x} is outside the bounds [{}, {}]",
                lo[k], hi[k]
            ));
        }
    }
    if let Some((k, x)) = ind
        .f
        .iter()
        .enumerate()
        .find(|(_, x)| !x.is_finite() || x.abs() > LIMIT)
    {
        return Err(format!(
            "individual {i}: objective {k} = {x} is not a finite value of this problem"
        ));
    }
    if let Some((k, x)) = ind.g.iter().enumerate().find(|(_, x)| x.is_infinite()) {
        return Err(format!(
            "individual {i}: constraint {k} = {x} is not a value of this problem"
        ));
    }
    // The violation as the optimiser computes it (a NaN constraint is
    // an infinite violation).
    let cv = crate::opt::Evaluated {
        f: Vec::new(),
        g: ind.g.clone(),
        extra: Vec::new(),
    }
    .cv();
    let same =
        (cv.is_infinite() && ind.cv == cv) || (cv - ind.cv).abs() <= 1e-9 * cv.abs().max(1.0);
    if !same {
        return Err(format!(
            "individual {i}: violation {} ≠ the sum of its constraints' {cv}",
            ind.cv
        ));
    }
    Ok(())
}

/// A finished run.
pub(crate) struct RunOutcome {
    pub state: RunState,
    /// Wall time of this invocation (a resumed run counts from the resume), s.
    pub wall_time_s: f64,
}

/// Runs (or resumes) the optimisation, checkpointing after every
/// generation into `req.out`'s [`CHECKPOINT_PARTIAL`].
pub(crate) fn run_optimization(
    problem: &mut dyn Problem,
    req: &mut RunRequest,
) -> Result<RunOutcome, OptError> {
    req.settings.validate()?;
    let start = Instant::now();
    // A refused --resume creates and changes nothing.
    let saved = if req.resume {
        let path = resume_checkpoint(&req.out);
        Some(load_checkpoint(&path, problem, &req.settings)?)
    } else {
        None
    };
    std::fs::create_dir_all(&req.out).map_err(io(&req.out))?;
    crate::files::remove_stale_temporaries(&req.out);
    let mut nsga = match saved {
        Some(state) => Nsga2::resume(state)?,
        None => Nsga2::start(problem, req.settings.clone(), req.reference_point.clone())?,
    };
    let checkpoint = req.out.join(CHECKPOINT_PARTIAL);
    let save =
        |state: &RunState| -> Result<(), OptError> { write(&checkpoint, &checkpoint_json(state)?) };
    save(&nsga.state)?;
    if let Some(p) = req.progress.as_mut() {
        p(nsga.state.generation, nsga.state.settings.generations);
    }
    let stopped = || {
        req.stop
            .as_ref()
            .is_some_and(|s| s.load(std::sync::atomic::Ordering::SeqCst))
    };
    while !nsga.finished() {
        if stopped() {
            return Err(OptError::Interrupted {
                generation: nsga.state.generation,
                generations: nsga.state.settings.generations,
            });
        }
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
