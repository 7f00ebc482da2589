//! The result files of `isdlab optimize --out DIR`: the Pareto set and the
//! final population as CSV (one row per point: variables, objectives,
//! violation, extra values), the hypervolume history, `run.json` and two
//! PNG plots.

use serde_json::json;

use crate::files::FileSet;
use crate::json::json_number;
use crate::opt::nsga2::{pareto_set, Individual};
use crate::opt::run::{checkpoint_json, RunOutcome, RunRequest, CHECKPOINT, CHECKPOINT_PARTIAL};
use crate::opt::{OptError, Problem};

/// The extra values that go into the CSV: those not named like a variable
/// or an objective (the suspension problem's extras repeat its objectives,
/// and a column name appears once).
fn kept_extras(problem: &dyn Problem) -> Vec<usize> {
    let mut seen = problem.var_names();
    seen.extend(problem.obj_names());
    seen.push("cv".into());
    problem
        .extra_names()
        .iter()
        .enumerate()
        .filter(|(_, n)| !seen.contains(n))
        .map(|(k, _)| k)
        .collect()
}

fn csv_header(problem: &dyn Problem) -> String {
    let mut cols = problem.var_names();
    cols.extend(problem.obj_names());
    cols.push("cv".into());
    let extras = problem.extra_names();
    cols.extend(kept_extras(problem).into_iter().map(|k| extras[k].clone()));
    cols.join(",")
}

fn csv_rows(members: &[&Individual], extras: &[usize]) -> String {
    let mut s = String::new();
    for m in members {
        let mut vals: Vec<String> = m.x.iter().chain(&m.f).map(|v| format!("{v}")).collect();
        vals.push(format!("{}", m.cv));
        vals.extend(extras.iter().map(|&k| {
            let v = m.extra.get(k).copied().unwrap_or(f64::NAN);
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

/// `passive.json`: the suspension problem's constraint reference (its
/// manoeuvre, road seed and passive metrics).
fn passive_json(model: &crate::studies::optimize::SuspensionModel) -> String {
    let passive = json!({
        "topology": "passive",
        "maneuver": model.config.maneuver.kind.name(),
        "road_seed": model.road_seed,
        "metrics": model.passive.to_json(),
    });
    serde_json::to_string_pretty(&passive).unwrap_or_default() + "\n"
}

/// Writes `pareto.csv`, `population.csv`, `history.csv`, `run.json`,
/// `pareto.png`, `history.png`, `checkpoint.json` and, for the suspension
/// problem (`passive`), `passive.json` of a finished run into `req.out`,
/// as one set that also removes the run's `checkpoint.partial.json`.
pub fn write_results(
    problem: &dyn Problem,
    outcome: &RunOutcome,
    req: &RunRequest,
    passive: Option<&crate::studies::optimize::SuspensionModel>,
) -> Result<(), OptError> {
    let state = &outcome.state;
    let wall_s = outcome.wall_time_s;
    // One set: the result files appear together or not at all.
    let mut set = FileSet::new(&req.out)?;
    let header = csv_header(problem);
    let extras = kept_extras(problem);
    let pareto = pareto_set(&state.population);
    set.bytes(
        "pareto.csv",
        format!("{header}\n{}", csv_rows(&pareto, &extras)).as_bytes(),
    )?;
    let all: Vec<&Individual> = state.population.iter().collect();
    set.bytes(
        "population.csv",
        format!("{header}\n{}", csv_rows(&all, &extras)).as_bytes(),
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
    set.bytes("history.csv", hist.as_bytes())?;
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
    let run_json = serde_json::to_string_pretty(&run).unwrap_or_default() + "\n";
    let names = problem.obj_labels();
    let reference = problem.reference_objectives();
    let pop_f: Vec<Vec<f64>> = state
        .population
        .iter()
        .filter(|i| i.feasible())
        .map(|i| i.f.clone())
        .collect();
    let par_f: Vec<Vec<f64>> = pareto.iter().map(|i| i.f.clone()).collect();
    // 95 % error bars on a robust problem's points (every point or none).
    let par_errors: Vec<Vec<f64>> = pareto
        .iter()
        .map(|i| problem.obj_errors(&i.extra))
        .collect::<Option<_>>()
        .unwrap_or_default();
    let title = format!(
        "{}: feasible non-dominated set after {} generations",
        state.problem, state.generation
    );
    set.drawn("pareto.png", |p| {
        crate::report::plots::pareto_scatter(
            p,
            &title,
            &names,
            &pop_f,
            &par_f,
            &par_errors,
            reference.as_deref(),
        )
    })?;
    let hv: Vec<(f64, f64)> = state
        .history
        .iter()
        .filter_map(|h| h.hypervolume.map(|v| (h.generation as f64, v)))
        .collect();
    set.drawn("history.png", |p| {
        crate::report::plots::line_plot(
            p,
            &format!("{}: hypervolume per generation", state.problem),
            "generation",
            "hypervolume",
            &hv,
            true,
        )
    })?;
    if let Some(model) = passive {
        set.bytes("passive.json", passive_json(model).as_bytes())?;
    }
    set.bytes(CHECKPOINT, checkpoint_json(state)?.as_bytes())?;
    set.remove(CHECKPOINT_PARTIAL);
    // The record last.
    set.bytes("run.json", run_json.as_bytes())?;
    Ok(set.commit()?)
}
