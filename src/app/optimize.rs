//! `isdlab optimize --problem NAME` (an NSGA-II benchmark) and `isdlab
//! optimize --topology EXPR` (the suspension problem of one network, with
//! its confirmation on the f64 reference for a GPU run), checkpointed
//! after every generation and written as one set.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use super::AppError;
use crate::config::Config;
use crate::engine::open::{open_backend, Backend, BackendKind};
use crate::model::network::Topology;
use crate::opt::nsga2::{RunState, Settings};
use crate::opt::problems::Benchmark;
use crate::opt::run::{run_optimization, RunRequest};
use crate::report::optimize::{front_summary, write_results, SuspensionReport};
use crate::studies::confirm::confirm_state;
use crate::studies::montecarlo::MonteCarlo;
use crate::studies::optimize::SuspensionProblem;

/// What `isdlab optimize` optimises.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum OptimizeProblem {
    /// An NSGA-II benchmark (`--problem`).
    Benchmark(String),
    /// The suspension problem of one network (`--topology`).
    Topology(String),
    /// The topology search over a budget or list (`--networks`).
    Networks(String),
}

impl OptimizeProblem {
    /// The problem of `--problem`, `--topology` and `--networks`: one of
    /// them is given.
    pub fn of(
        problem: Option<&str>,
        topology: Option<&str>,
        networks: Option<&str>,
    ) -> Result<OptimizeProblem, AppError> {
        let input = |m: &str| Err(AppError::Input(m.to_string()));
        match (problem, topology, networks) {
            (_, _, Some(n)) => Ok(OptimizeProblem::Networks(n.to_string())),
            (Some(_), Some(_), None) => input("give either --problem or --topology, not both"),
            (None, None, None) => input("give --problem (zdt1, zdt2, zdt3, dtlz2, bnh, tnk, osy) or --topology (the suspension problem)"),
            (None, Some(t), None) => Ok(OptimizeProblem::Topology(t.to_string())),
            (Some(p), None, None) => Ok(OptimizeProblem::Benchmark(p.to_string())),
        }
    }

    /// The suspension problem (of one network or of a search), not a
    /// benchmark.
    pub fn is_suspension(&self) -> bool {
        !matches!(self, OptimizeProblem::Benchmark(_))
    }

    /// NSGA-II's settings for this problem: the population and
    /// generations given, or the defaults (200 × 100 for the suspension
    /// problem, 100 × 250 for a benchmark); `given` supplies the rest.
    /// Validated.
    pub fn settings(
        &self,
        pop: Option<usize>,
        gens: Option<usize>,
        given: Settings,
    ) -> Result<Settings, AppError> {
        let suspension = self.is_suspension();
        let settings = Settings {
            pop_size: pop.unwrap_or(if suspension { 200 } else { 100 }),
            generations: gens.unwrap_or(if suspension { 100 } else { 250 }),
            ..given
        };
        settings.validate()?;
        Ok(settings)
    }
}

/// How an optimisation runs.
pub struct OptimizeRunOptions {
    /// Its directory (taken by the caller).
    pub out: PathBuf,
    /// Continue from the checkpoint in `out`.
    pub resume: bool,
    /// Called after every generation with (generation, generations).
    pub progress: Option<Box<dyn FnMut(usize, usize)>>,
    /// Set to stop after the current generation, the checkpoint written.
    pub stop: Option<Arc<AtomicBool>>,
}

impl OptimizeRunOptions {
    fn request(
        self,
        settings: Settings,
        reference_point: Vec<f64>,
        context: serde_json::Value,
    ) -> RunRequest {
        RunRequest {
            settings,
            reference_point,
            out: self.out,
            resume: self.resume,
            context,
            progress: self.progress,
            stop: self.stop,
        }
    }
}

/// Runs a benchmark problem (`Benchmark::from_name`: zdt1, zdt2, zdt3,
/// dtlz2, bnh, tnk, osy) and writes its files; returns its final state.
pub fn benchmark(
    mut problem: Benchmark,
    settings: Settings,
    opts: OptimizeRunOptions,
) -> Result<RunState, AppError> {
    let reference = problem.reference_point();
    let mut req = opts.request(
        settings,
        reference,
        serde_json::json!({"kind": "benchmark"}),
    );
    let outcome = run_optimization(&mut problem, &mut req)?;
    write_results(&problem, &outcome, &req, None)?;
    Ok(outcome.state)
}

/// The suspension problem of one network.
#[derive(Clone, Debug)]
pub struct SuspensionRequest {
    /// The configuration (validated) and its Monte Carlo set (robust
    /// design where it is statistical).
    pub config: Config,
    pub mc: MonteCarlo,
    /// The network (a preset or an expression, resolved).
    pub topology: Arc<Topology>,
    pub settings: Settings,
    /// Confirm a GPU run's front on the f64 reference.
    pub confirm: bool,
}

/// A finished suspension optimisation.
pub struct SuspensionDone {
    pub state: RunState,
    /// What the front is against passive, a line each (the confirmation's
    /// last, with its wall time).
    pub summary: Vec<String>,
}

/// `isdlab optimize --topology`'s problem for a caller's own optimiser
/// (the Python package's pymoo problem): the same variables, box,
/// objectives and constraints against the same passive reference (the
/// mean over `mc`'s realisations where it is statistical), on a backend
/// it owns. `Problem::evaluate` sends a population as one backend call
/// (one per group of realisations with Monte Carlo).
pub fn suspension_problem(
    config: Config,
    mc: MonteCarlo,
    topology: Arc<Topology>,
    backend: Backend,
) -> Result<SuspensionProblem<'static>, AppError> {
    config.validate()?;
    let road_seed = config.road.seed;
    Ok(SuspensionProblem::owning(config, topology, road_seed, backend)?.with_monte_carlo(mc)?)
}

/// Runs the suspension problem on `backend` against its passive
/// reference, confirms a GPU run's front on the cpu backend and writes
/// its files.
pub fn suspension(
    r: SuspensionRequest,
    backend: &mut Backend,
    opts: OptimizeRunOptions,
) -> Result<SuspensionDone, AppError> {
    let on_gpu = backend.adapter().is_some();
    let backend_context = backend.context();
    let road_seed = r.config.road.seed;
    let mut problem = SuspensionProblem::new(r.config, r.topology, road_seed, backend.evaluator())?
        .with_monte_carlo(r.mc)?;
    let context = problem.run_context(&backend_context);
    let mut req = opts.request(r.settings, problem.reference_point(), context);
    let mut outcome = run_optimization(&mut problem, &mut req)?;
    let confirmation = if on_gpu && r.confirm {
        let started = std::time::Instant::now();
        let mut cpu = open_backend(BackendKind::Cpu, None, None, req.settings.pop_size)?;
        let c = confirm_state(&problem, &outcome.state, cpu.evaluator())?;
        let wall = started.elapsed().as_secs_f64();
        outcome.wall_time_s += wall;
        Some((c, wall))
    } else {
        None
    };
    let report = SuspensionReport {
        model: &problem,
        confirmation: confirmation.as_ref().map(|(c, _)| c),
    };
    write_results(&problem, &outcome, &req, Some(report))?;
    let mut summary = front_summary(
        &outcome.state,
        &problem,
        confirmation.as_ref().map(|(c, _)| c),
    );
    if let Some((_, wall)) = &confirmation {
        if let Some(last) = summary.last_mut() {
            last.push_str(&format!(" ({wall:.2} s)"));
        }
    }
    Ok(SuspensionDone {
        state: outcome.state,
        summary,
    })
}
