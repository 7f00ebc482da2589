//! A whole optimisation run with its files: checkpoint after every
//! generation, `--resume`, and the result files of `isdlab optimize`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde_json::json;

use super::nsga2::{pareto_set, Individual, Nsga2, RunState, Settings};
use super::{OptError, Problem};
use crate::report::{json_number, write_atomic};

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

fn io<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> OptError + '_ {
    move |e| OptError::Io(format!("{}: {e}", path.display()))
}

fn write(path: &Path, text: &str) -> Result<(), OptError> {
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

fn csv_header(problem: &dyn Problem) -> String {
    let mut cols = problem.var_names();
    cols.extend(problem.obj_names());
    cols.push("cv".into());
    cols.extend(problem.extra_names());
    cols.join(",")
}

fn csv_rows(members: &[&Individual]) -> String {
    let mut s = String::new();
    for m in members {
        let mut vals: Vec<String> = m.x.iter().chain(&m.f).map(|v| format!("{v}")).collect();
        vals.push(format!("{}", m.cv));
        vals.extend(m.extra.iter().map(|v| {
            if v.is_finite() {
                format!("{v}")
            } else {
                String::new()
            }
        }));
        s.push_str(&vals.join(","));
        s.push('\n');
    }
    s
}

/// Runs (or resumes) the optimisation and writes every result file.
pub fn run_optimization(
    problem: &mut dyn Problem,
    mut req: RunRequest,
) -> Result<RunState, OptError> {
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
        let text = serde_json::to_string(state).map_err(|e| OptError::Io(e.to_string()))?;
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
    let wall = start.elapsed().as_secs_f64();
    write_results(problem, &nsga.state, &req, wall)?;
    Ok(nsga.state)
}

fn write_results(
    problem: &dyn Problem,
    state: &RunState,
    req: &RunRequest,
    wall_s: f64,
) -> Result<(), OptError> {
    let out = &req.out;
    let header = csv_header(problem);
    let pareto = pareto_set(&state.population);
    write(
        &out.join("pareto.csv"),
        &format!("{header}\n{}", csv_rows(&pareto)),
    )?;
    let all: Vec<&Individual> = state.population.iter().collect();
    write(
        &out.join("population.csv"),
        &format!("{header}\n{}", csv_rows(&all)),
    )?;
    let mut hist = String::from("generation,evaluations,feasible,hypervolume\n");
    for h in &state.history {
        hist.push_str(&format!(
            "{},{},{},{}\n",
            h.generation,
            h.evaluations,
            h.feasible,
            h.hypervolume.map(|v| v.to_string()).unwrap_or_default()
        ));
    }
    write(&out.join("history.csv"), &hist)?;
    let run = json!({
        "problem": state.problem,
        "settings": state.settings,
        "seed": state.settings.seed,
        "generations": state.generation,
        "evaluations": state.evaluations,
        "pareto_points": pareto.len(),
        "reference_point": state.reference_point,
        "final_hypervolume": state.history.last().and_then(|h| h.hypervolume).map(json_number),
        "wall_time_s": wall_s,
        "resumed": req.resume,
        "versions": {"isdlab": env!("CARGO_PKG_VERSION")},
        "context": req.context,
    });
    write(
        &out.join("run.json"),
        &(serde_json::to_string_pretty(&run).unwrap_or_default() + "\n"),
    )?;
    let names = problem.obj_names();
    let pop_f: Vec<Vec<f64>> = state
        .population
        .iter()
        .filter(|i| i.feasible())
        .map(|i| i.f.clone())
        .collect();
    let par_f: Vec<Vec<f64>> = pareto.iter().map(|i| i.f.clone()).collect();
    let title = format!(
        "{}: feasible non-dominated set after {} generations",
        state.problem, state.generation
    );
    // Plots are written to a temporary name and renamed, like every result.
    let plot = |name: &str, f: &dyn Fn(&Path) -> Result<(), String>| -> Result<(), OptError> {
        let tmp = out.join(format!(".{name}.{}.tmp.png", std::process::id()));
        f(&tmp).map_err(|e| OptError::Io(format!("{name}: {e}")))?;
        std::fs::rename(&tmp, out.join(name)).map_err(io(out))
    };
    plot("pareto.png", &|p| {
        crate::plots::pareto_scatter(p, &title, &names, &pop_f, &par_f)
    })?;
    let hv: Vec<(f64, f64)> = state
        .history
        .iter()
        .filter_map(|h| h.hypervolume.map(|v| (h.generation as f64, v)))
        .collect();
    plot("history.png", &|p| {
        crate::plots::line_plot(
            p,
            &format!("{}: hypervolume per generation", state.problem),
            "generation",
            "hypervolume",
            &hv,
        )
    })?;
    Ok(())
}
