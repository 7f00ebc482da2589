//! The result files of `isdlab optimize --out DIR`: the Pareto set and the
//! final population as CSV (one row per point: variables, objectives,
//! violation, extra values), the hypervolume history, `run.json` and two
//! PNG plots.

use serde_json::json;

use crate::config::{Config, SuspensionParams};
use crate::files::FileSet;
use crate::json::json_number;
use crate::model::network::Network;
use crate::model::suspension::{network_params, SuspensionParam};
use crate::opt::nsga2::{pareto_set, Individual};
use crate::opt::run::{checkpoint_json, RunOutcome, RunRequest, CHECKPOINT, CHECKPOINT_PARTIAL};
use crate::opt::{OptError, Problem};
use crate::studies::confirm::{Confirmation, ConfirmedPoint, CONFIRMATION_JSON};
use crate::studies::design::{change_pct, params_text, Conditions, DesignIds};
use crate::studies::montecarlo::MonteCarlo;
use crate::studies::optimize::{Goals, SuspensionModel};
use crate::studies::scan::{csv_number as number, csv_text};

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

fn csv_rows(members: &[&Individual], extras: &[usize]) -> Vec<Vec<String>> {
    members
        .iter()
        .map(|m| {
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
            vals
        })
        .collect()
}

/// The columns a suspension front adds after the values: `design` and
/// `params` (every row), then `knee` and, on a front confirmed on the
/// reference, the reference's metrics (`ref_…`), `ref_cv`, `confirmed` and
/// `within_tolerance` (the front's rows only).
pub(crate) fn design_columns(front: bool, confirmed: bool, goals: &Goals) -> Vec<String> {
    let mut cols = vec!["design".to_string(), "params".to_string()];
    if front {
        cols.push("knee".into());
        if confirmed {
            cols.extend(goals.reported().iter().map(|n| format!("ref_{n}")));
            cols.extend(["ref_cv", "confirmed", "within_tolerance"].map(String::from));
        }
    }
    cols
}

/// The reference's columns of one point ([`design_columns`]).
pub(crate) fn reference_fields(p: Option<&ConfirmedPoint>, goals: &Goals) -> Vec<String> {
    match p {
        Some(p) => {
            let mut v: Vec<String> = goals
                .reported()
                .iter()
                .map(|n| number(p.metric(n, goals)))
                .collect();
            v.push(number(p.cv()));
            v.push(u8::from(p.confirmed()).to_string());
            v.push(p.within_tolerance(goals).join(";"));
            v
        }
        None => vec![String::new(); goals.reported().len() + 3],
    }
}

/// The knee of a front ([`crate::studies::design::knee`]): the feasible
/// point of largest smallest improvement over `reference`, among the
/// points the reference confirms where there is a confirmation.
pub(crate) fn front_knee(
    front: &[&Individual],
    reference: &[f64],
    confirmation: Option<&Confirmation>,
) -> Option<usize> {
    crate::studies::design::knee(
        front
            .iter()
            .map(|i| (i.f.as_slice(), knee_eligible(i, confirmation))),
        reference,
    )
}

/// Whether a front's point may be its knee: feasible and, where the front
/// was confirmed on the reference, confirmed.
pub(crate) fn knee_eligible(i: &Individual, confirmation: Option<&Confirmation>) -> bool {
    i.feasible() && confirmation.is_none_or(|c| c.point(&i.x).is_some_and(|p| p.confirmed()))
}

/// The design ids and `--params` texts of the suspension problem's
/// points on one network: its optimised parameters set on the
/// configuration's values, as the problem's lanes set them.
pub(crate) struct RowDesigns {
    network: Network,
    base: SuspensionParams,
    setters: Vec<&'static SuspensionParam>,
    ids: DesignIds,
    drawn: Vec<String>,
    /// The problem's objectives and constraints.
    pub(crate) goals: Goals,
}

impl RowDesigns {
    /// The points of `network` under `config` and the Monte Carlo set
    /// `mc` (robust design where it is statistical), judged by `goals`.
    pub(crate) fn new(
        network: &Network,
        config: &Config,
        mc: &MonteCarlo,
        goals: Goals,
    ) -> RowDesigns {
        let ids = DesignIds::new(&Conditions::new(config, mc));
        let setters = network_params(network);
        let drawn = ids.drawn(network, &setters);
        RowDesigns {
            network: network.clone(),
            base: config.suspension,
            setters,
            ids,
            drawn,
            goals,
        }
    }

    /// The points of a problem.
    pub(crate) fn of_model(model: &SuspensionModel) -> RowDesigns {
        RowDesigns::new(
            &model.topology.network,
            &model.config,
            &model.evaluation_set(),
            model.goals().clone(),
        )
    }

    /// The id of decision vector `x`.
    pub(crate) fn id(&self, x: &[f64]) -> String {
        let mut p = self.base;
        for (param, v) in self.setters.iter().zip(x) {
            param.assign(&mut p, *v);
        }
        self.ids.id(&self.network, &p, &self.drawn)
    }

    /// `x` as `--params` takes it (the optimised parameters).
    pub(crate) fn params(&self, x: &[f64]) -> String {
        params_text(self.setters.iter().map(|p| p.name).zip(x.iter().copied()))
    }
}

/// What the result files of the suspension problem add to a benchmark's:
/// the problem (its passive reference, its points' designs) and, for a
/// front found on the GPU, its confirmation on the reference.
pub(crate) struct SuspensionReport<'a> {
    pub model: &'a SuspensionModel,
    pub confirmation: Option<&'a Confirmation>,
}

/// `passive.json`: the suspension problem's constraint reference (its
/// manoeuvre, road seed and passive metrics).
fn passive_json(model: &SuspensionModel) -> String {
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
pub(crate) fn write_results(
    problem: &dyn Problem,
    outcome: &RunOutcome,
    req: &RunRequest,
    suspension: Option<SuspensionReport>,
) -> Result<(), OptError> {
    let state = &outcome.state;
    let wall_s = outcome.wall_time_s;
    // One set: the result files appear together or not at all.
    let mut set = FileSet::new(&req.out)?;
    let header = csv_header(problem);
    let extras = kept_extras(problem);
    let pareto = pareto_set(&state.population);
    let all: Vec<&Individual> = state.population.iter().collect();
    let confirmation = suspension.as_ref().and_then(|s| s.confirmation);
    let knee = suspension
        .as_ref()
        .and_then(|_| front_knee(&pareto, &state.reference_point, confirmation));
    let designs = suspension.as_ref().map(|s| RowDesigns::of_model(s.model));
    let table = |members: &[&Individual], front: bool| -> String {
        let mut head = header.clone();
        let mut rows = csv_rows(members, &extras);
        if let Some(d) = &designs {
            head = format!(
                "{head},{}",
                design_columns(front, confirmation.is_some(), &d.goals).join(",")
            );
            for (k, (row, m)) in rows.iter_mut().zip(members).enumerate() {
                row.push(d.id(&m.x));
                row.push(csv_text(&d.params(&m.x)));
                if front {
                    row.push(u8::from(knee == Some(k)).to_string());
                    if let Some(c) = confirmation {
                        row.extend(reference_fields(c.point(&m.x), &d.goals));
                    }
                }
            }
        }
        let mut out = head + "\n";
        for r in rows {
            out.push_str(&r.join(","));
            out.push('\n');
        }
        out
    };
    set.bytes("pareto.csv", table(&pareto, true).as_bytes())?;
    set.bytes("population.csv", table(&all, false).as_bytes())?;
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
    let mut run = json!({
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
    if let Some(d) = &designs {
        run["knee"] = knee
            .map(|k| knee_json(pareto[k], &state.reference_point, d, confirmation))
            .unwrap_or_default();
        if let Some(c) = confirmation {
            run["confirmation"] = confirmation_json(c, &d.goals);
        }
    }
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
    let knee_f = knee.map(|k| pareto[k].f.clone());
    set.drawn("pareto.png", |p| {
        crate::report::plots::pareto_scatter(
            p,
            &title,
            &names,
            &pop_f,
            &par_f,
            &par_errors,
            reference.as_deref(),
            knee_f.as_deref(),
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
    if let Some(s) = &suspension {
        set.bytes("passive.json", passive_json(s.model).as_bytes())?;
        match s.confirmation {
            Some(c) => set.bytes(CONFIRMATION_JSON, c.to_json_text().as_bytes())?,
            None => set.remove(CONFIRMATION_JSON),
        }
    }
    set.bytes(CHECKPOINT, checkpoint_json(state)?.as_bytes())?;
    set.remove(CHECKPOINT_PARTIAL);
    // The record last.
    set.bytes("run.json", run_json.as_bytes())?;
    Ok(set.commit()?)
}

/// The knee as run.json records it: its design, its values, its
/// objectives and their changes against passive (and the reference's).
pub(crate) fn knee_json(
    knee: &Individual,
    reference: &[f64],
    designs: &RowDesigns,
    confirmation: Option<&Confirmation>,
) -> serde_json::Value {
    let objectives = designs.goals.objectives();
    let mut v = json!({
        "design": designs.id(&knee.x),
        "params": designs.params(&knee.x),
        "objectives": objectives.iter().zip(&knee.f).map(|(n, f)| (n.to_string(), json_number(*f))).collect::<serde_json::Map<_, _>>(),
        "change_pct": objectives.iter().zip(&knee.f).zip(reference)
            .map(|((n, f), r)| (n.to_string(), change_pct(n, *f, *r).map(json_number).unwrap_or_default()))
            .collect::<serde_json::Map<_, _>>(),
    });
    if let Some(p) = confirmation.and_then(|c| c.point(&knee.x)) {
        v["reference"] = json!({
            "objectives": objectives.iter().map(|n| (n.to_string(), json_number(p.metric(n, &designs.goals)))).collect::<serde_json::Map<_, _>>(),
            "confirmed": p.confirmed(),
            "within_tolerance": p.within_tolerance(&designs.goals),
        });
    }
    v
}

/// A front's confirmation as run.json records it.
pub(crate) fn confirmation_json(c: &Confirmation, goals: &Goals) -> serde_json::Value {
    json!({
        "backend": c.backend,
        "points": c.points.len(),
        "unconfirmed": c.unconfirmed(),
        "within_tolerance": c.within_tolerance(goals),
        "passive": c.passive.to_json(),
    })
}

/// The line an optimisation ends with: its problem and settings, the
/// evaluations, the last generation's feasible count and hypervolume, the
/// wall time `wall` s and the directory `out` it wrote.
pub fn run_line(state: &crate::opt::nsga2::RunState, wall: f64, out: &std::path::Path) -> String {
    let last = state.history.last();
    format!(
        "isdlab optimize: {} pop {} gens {} seed {}: {} evaluations, {} feasible, hypervolume {}, {wall:.2} s; wrote {}",
        state.problem,
        state.settings.pop_size,
        state.generation,
        state.settings.seed,
        state.evaluations,
        last.map(|h| h.feasible).unwrap_or(0),
        last.and_then(|h| h.hypervolume)
            .map(|v| format!("{v:.6e}"))
            .unwrap_or_else(|| "-".into()),
        out.display()
    )
}

/// What `optimize` prints of a suspension front: the knee and the best
/// point of each objective, each with its design, its objectives and their
/// changes against passive and its values, then the reference's verdict on
/// a GPU front.
pub(crate) fn front_summary(
    state: &crate::opt::nsga2::RunState,
    model: &SuspensionModel,
    confirmation: Option<&Confirmation>,
) -> Vec<String> {
    let pareto = pareto_set(&state.population);
    let reference = &state.reference_point;
    let designs = RowDesigns::of_model(model);
    let describe = |i: &Individual| {
        let changes = objective_changes(&i.f, reference, true, model.goals().objectives());
        let confirmed = match confirmation.and_then(|c| c.point(&i.x)) {
            Some(p) if !p.confirmed() => " [NOT confirmed by the reference]",
            Some(p) if !p.within_tolerance(model.goals()).is_empty() => {
                " [decided within tolerance]"
            }
            _ => "",
        };
        format!(
            "design {}: {}; {}{confirmed}",
            designs.id(&i.x),
            changes.join(", "),
            designs.params(&i.x)
        )
    };
    let mut lines = Vec::new();
    match front_knee(&pareto, reference, confirmation) {
        Some(k) => lines.push(format!("knee:    {}", describe(pareto[k]))),
        None => lines.push("knee:    none (no feasible point)".into()),
    }
    for (j, o) in model.goals().objectives().iter().enumerate() {
        let best = pareto
            .iter()
            .filter(|i| i.feasible())
            .min_by(|a, b| a.f[j].total_cmp(&b.f[j]));
        if let Some(b) = best {
            lines.push(format!("best {:<3} {}", short_name(o), describe(b)));
        }
    }
    if let Some(c) = confirmation {
        lines.push(format!(
            "reference (cpu, f64): {} of {} front points confirmed, {} with a constraint decided within the cross-check's tolerance",
            c.points.len() - c.unconfirmed(),
            c.points.len(),
            c.within_tolerance(model.goals())
        ));
    }
    lines
}

/// BA, RA, PA, SWS, DTL for the metrics that have a short name.
pub(crate) fn short_name(metric: &str) -> &str {
    match metric {
        "body_acc_rms" => "BA",
        "roll_acc_rms" => "RA",
        "pitch_acc_rms" => "PA",
        "sws_rms" => "SWS",
        "dtl_rms" => "DTL",
        other => other,
    }
}

/// A point's objectives as the summaries print them: `BA -2.96 %` each,
/// with the value (`BA -2.96 % (0.185060)`) where `values`.
pub(crate) fn objective_changes(
    f: &[f64],
    reference: &[f64],
    values: bool,
    objectives: &[&str],
) -> Vec<String> {
    objectives
        .iter()
        .zip(f)
        .zip(reference)
        .map(|((n, f), r)| {
            let c = change_pct(n, *f, *r)
                .map(|c| format!("{c:+.2} %"))
                .unwrap_or_else(|| "-".into());
            if values {
                format!("{} {c} ({f:.6})", short_name(n))
            } else {
                format!("{} {c}", short_name(n))
            }
        })
        .collect()
}
