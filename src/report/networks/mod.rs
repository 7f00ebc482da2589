//! The result files of a network search (`isdlab optimize --networks`)
//! that span the networks: `networks.csv` (one row per network, ranked by
//! hypervolume), `combined_pareto.csv` (the non-dominated set over every
//! network), `history.csv` (every island's generations), `run.json` and two
//! plots (the combined front coloured by network, the hypervolume per
//! network as a ranked bar chart). Each network's own files are under
//! `networks/ID/` (`crate::report::optimize::write_results`). The same
//! function writes a run's files and a merge's, from the islands' states
//! alone, so a merged search has exactly a single run's bytes (but the
//! wall time).

use std::path::Path;

mod plots;

use serde_json::json;

use crate::engine::batch::BatchEvaluator;
use crate::files::FileSet;
use crate::json::json_number;
use crate::opt::nsga2::{dominates, pareto_set, Individual, RunState};
use crate::opt::run::{RunOutcome, RunRequest};
use crate::opt::OptError;
use crate::report::optimize::{
    design_columns, front_knee, knee_eligible, knee_json, objective_changes, reference_fields,
    short_name, RowDesigns, SuspensionReport,
};
use crate::studies::confirm::{Confirmation, ConfirmedPoint};
use crate::studies::design::change_pct;
use crate::studies::networks::{island_dir, SearchNetwork, SearchOutcome, SearchRecord};
use crate::studies::optimize::{Goals, SuspensionProblem};
use crate::studies::scan::{csv_number as number, csv_text};

/// How many networks the combined-front plot names (the rest are grey).
pub(crate) const NAMED_NETWORKS: usize = 8;

/// How many networks the hypervolume bar chart shows.
pub(crate) const RANKED_BARS: usize = 40;

/// A network's summary row.
#[derive(Clone, Debug)]
pub(crate) struct NetworkSummary {
    pub index: usize,
    pub feasible: usize,
    pub pareto_points: usize,
    pub hypervolume: Option<f64>,
    /// The hypervolume as a share of the box between the origin and the
    /// passive point (1 would be every objective at 0).
    pub hypervolume_share: Option<f64>,
    pub front_points: usize,
    /// Per objective: the best value on the feasible front relative to
    /// passive, % (negative is better); each from its own point.
    pub best_change_pct: Vec<Option<f64>>,
    /// The island's knee: one design.
    pub knee: Option<KneeSummary>,
    /// Points of the island's front that the reference did not confirm
    /// (None where the front was not confirmed: a cpu search).
    pub unconfirmed: Option<usize>,
}

/// A front's knee in a summary: its design, values and changes.
#[derive(Clone, Debug)]
pub(crate) struct KneeSummary {
    pub design: String,
    pub params: String,
    /// Per objective, against passive, %.
    pub change_pct: Vec<Option<f64>>,
}

impl KneeSummary {
    fn of(i: &Individual, reference: &[f64], designs: &RowDesigns) -> KneeSummary {
        KneeSummary {
            design: designs.id(&i.x),
            params: designs.params(&i.x),
            change_pct: designs
                .goals
                .objectives()
                .iter()
                .zip(&i.f)
                .zip(reference)
                .map(|((n, f), r)| change_pct(n, *f, *r))
                .collect(),
        }
    }
}

/// The design ids of every island's points: the network of each, under
/// the search's configuration and Monte Carlo set (from its record, which
/// a merge has too).
pub(crate) fn island_designs(
    nets: &[SearchNetwork],
    record: &SearchRecord,
) -> Result<Vec<RowDesigns>, OptError> {
    let identity = record.identity()?;
    let goals = search_goals(record)?;
    nets.iter()
        .map(|n| {
            let network =
                crate::model::network::parse(&n.expression).map_err(|e| OptError::Checkpoint {
                    path: "search.json".into(),
                    message: format!("network {}: {e}", n.id),
                })?;
            Ok(RowDesigns::new(
                &network,
                &identity.config,
                &identity.monte_carlo,
                goals.clone(),
            ))
        })
        .collect()
}

/// The objectives and constraints of a search (from its record, which a
/// merge has too).
pub(crate) fn search_goals(record: &SearchRecord) -> Result<Goals, OptError> {
    Goals::of_config(&record.identity()?.config)
        .map_err(|e| OptError::Engine(crate::engine::EngineError::from(e)))
}

/// The combined front's knee (an index into `front`).
pub(crate) fn combined_knee(
    states: &[RunState],
    front: &[(usize, &Individual)],
    confirmations: &[Option<Confirmation>],
) -> Option<usize> {
    let reference = states.first()?.reference_point.clone();
    crate::studies::design::knee(
        front.iter().map(|(k, i)| {
            let c = confirmations.get(*k).and_then(Option::as_ref);
            (i.f.as_slice(), knee_eligible(i, c))
        }),
        &reference,
    )
}

/// Names of a point's extra values (the constrained metrics, and the
/// judged metrics' spreads in robust design).
fn extra_names(states: &[RunState], goals: &Goals) -> Vec<String> {
    let constrained = goals.constrained();
    let mut names: Vec<String> = constrained.iter().map(|s| s.to_string()).collect();
    let robust = states
        .iter()
        .flat_map(|s| s.population.first())
        .any(|i| i.extra.len() > constrained.len());
    if robust {
        names.extend(goals.reported().iter().map(|s| format!("{s}_sd")));
    }
    names
}

/// The combined front: the feasible non-dominated points over every
/// network, as (network index, point), sorted by the objectives, then by
/// network order.
pub(crate) fn combined_front(states: &[RunState]) -> Vec<(usize, &Individual)> {
    let all: Vec<(usize, &Individual)> = states
        .iter()
        .enumerate()
        .flat_map(|(k, s)| pareto_set(&s.population).into_iter().map(move |i| (k, i)))
        .collect();
    let mut front: Vec<(usize, &Individual)> = all
        .iter()
        .filter(|(_, a)| !all.iter().any(|(_, b)| dominates(&b.f, &a.f)))
        .copied()
        .collect();
    front.sort_by(|(ka, a), (kb, b)| {
        a.f.iter()
            .zip(&b.f)
            .map(|(x, y)| x.total_cmp(y))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(ka.cmp(kb))
    });
    front
}

/// Every network's summary, ranked: by hypervolume (larger first; none
/// last), then by search order.
pub(crate) fn summaries(
    states: &[RunState],
    front: &[(usize, &Individual)],
    designs: &[RowDesigns],
    confirmations: &[Option<Confirmation>],
) -> Vec<NetworkSummary> {
    let mut rows: Vec<NetworkSummary> = states
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let pareto = pareto_set(&s.population);
            let confirmation = confirmations.get(k).and_then(Option::as_ref);
            let knee = front_knee(&pareto, &s.reference_point, confirmation)
                .map(|i| KneeSummary::of(pareto[i], &s.reference_point, &designs[k]));
            let best_change_pct = (0..s.reference_point.len())
                .map(|j| {
                    pareto
                        .iter()
                        .map(|i| i.f[j])
                        .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.min(v))))
                        .map(|v| (v / s.reference_point[j] - 1.0) * 100.0)
                })
                .collect();
            NetworkSummary {
                index: k,
                feasible: s.population.iter().filter(|i| i.feasible()).count(),
                pareto_points: pareto.len(),
                hypervolume: s.history.last().and_then(|h| h.hypervolume),
                hypervolume_share: s
                    .history
                    .last()
                    .and_then(|h| h.hypervolume)
                    .map(|v| v / s.reference_point.iter().product::<f64>())
                    .filter(|v| v.is_finite()),
                front_points: front.iter().filter(|(n, _)| *n == k).count(),
                best_change_pct,
                knee,
                unconfirmed: confirmation.map(Confirmation::unconfirmed),
            }
        })
        .collect();
    rows.sort_by(|a, b| {
        let hv = |r: &NetworkSummary| r.hypervolume.unwrap_or(f64::NEG_INFINITY);
        hv(b).total_cmp(&hv(a)).then(a.index.cmp(&b.index))
    });
    rows
}

/// Writes each island's own files into `networks/ID/`, exactly as
/// `isdlab optimize --topology EXPR --seed S` writes them (`backend` only
/// stands behind the problem's interface; nothing is evaluated).
pub(crate) fn write_island_results(
    out: &Path,
    outcome: &SearchOutcome,
    context: &serde_json::Value,
    backend: &mut dyn BatchEvaluator,
) -> Result<(), OptError> {
    for (k, ((net, state), model)) in outcome
        .networks
        .iter()
        .zip(&outcome.states)
        .zip(&outcome.models)
        .enumerate()
    {
        let dir = island_dir(out, &net.id);
        let problem = SuspensionProblem::of_model(model.clone(), backend);
        let req = RunRequest {
            settings: state.settings.clone(),
            reference_point: problem.reference_point(),
            out: dir.clone(),
            resume: false,
            context: model.run_context(&context["backend"]),
            progress: None,
            stop: None,
        };
        let run = RunOutcome {
            state: state.clone(),
            wall_time_s: outcome.wall_time_s,
        };
        let report = SuspensionReport {
            model,
            confirmation: outcome.confirmations.get(k).and_then(Option::as_ref),
        };
        crate::report::optimize::write_results(&problem, &run, &req, Some(report))?;
    }
    Ok(())
}

/// Writes the search-wide files into `out`, as one set.
pub(crate) fn write_search_results(
    out: &Path,
    outcome: &SearchOutcome,
    context: &serde_json::Value,
) -> Result<(), OptError> {
    let nets: &[SearchNetwork] = &outcome.networks;
    let states = &outcome.states;
    let front = combined_front(states);
    let designs = island_designs(nets, &outcome.record)?;
    let confirmations = &outcome.confirmations;
    let ranked = summaries(states, &front, &designs, confirmations);
    let leading = leading_networks(&ranked);
    let knee = combined_knee(states, &front, confirmations);
    let gens = states.iter().map(|s| s.history.len()).max().unwrap_or(0);
    let goals = search_goals(&outcome.record)?;
    let mut set = FileSet::new(out)?;
    set.bytes(
        "networks.csv",
        networks_csv(nets, &ranked, front.len(), &goals).as_bytes(),
    )?;
    let combined = Combined {
        nets,
        states,
        front: &front,
        designs: &designs,
        confirmations,
        knee,
        goals: &goals,
    };
    set.bytes("combined_pareto.csv", combined.csv().as_bytes())?;
    set.bytes("history.csv", history_csv(nets, states, gens).as_bytes())?;
    let search = Search {
        outcome,
        front: &front,
        ranked: &ranked,
        leading: &leading,
        gens,
        combined: &combined,
    };
    plots::search_plots(&mut set, &search)?;
    // run.json, last.
    let run = run_json(&search, context);
    set.bytes(
        "run.json",
        (serde_json::to_string_pretty(&run).unwrap_or_default() + "\n").as_bytes(),
    )?;
    Ok(set.commit()?)
}

/// A finished search as its search-wide files see it.
struct Search<'a> {
    outcome: &'a SearchOutcome,
    front: &'a [(usize, &'a Individual)],
    ranked: &'a [NetworkSummary],
    /// The networks named in the combined plot (most front points first).
    leading: &'a [usize],
    /// Generations of the longest island.
    gens: usize,
    combined: &'a Combined<'a>,
}

impl<'a> Search<'a> {
    /// The search's record, networks and island states.
    fn parts(&self) -> (&'a SearchRecord, &'a [SearchNetwork], &'a [RunState]) {
        let o = self.outcome;
        (&o.record, &o.networks, &o.states)
    }
}

/// The networks with points on the combined front, most points first (at
/// most [`NAMED_NETWORKS`]).
fn leading_networks(ranked: &[NetworkSummary]) -> Vec<usize> {
    let mut by_share: Vec<&NetworkSummary> = ranked.iter().filter(|r| r.front_points > 0).collect();
    by_share.sort_by(|a, b| {
        b.front_points
            .cmp(&a.front_points)
            .then(a.index.cmp(&b.index))
    });
    by_share
        .iter()
        .take(NAMED_NETWORKS)
        .map(|r| r.index)
        .collect()
}

/// networks.csv: one row per network, ranked.
fn networks_csv(
    nets: &[SearchNetwork],
    ranked: &[NetworkSummary],
    front_len: usize,
    goals: &Goals,
) -> String {
    let mut csv = String::from("rank,id,expression,preset,parameters,island_seed,feasible,pareto_points,hypervolume,hypervolume_share,front_points,front_share");
    let objectives = goals.objectives();
    for o in objectives {
        csv.push_str(&format!(",best_{}_change_pct", o.trim_end_matches("_rms")));
    }
    csv.push_str(",knee_design");
    for o in objectives {
        csv.push_str(&format!(",knee_{}_change_pct", o.trim_end_matches("_rms")));
    }
    csv.push_str(",knee_params,unconfirmed\n");
    let share = |n: usize| {
        if front_len == 0 {
            0.0
        } else {
            n as f64 / front_len as f64
        }
    };
    for (rank, r) in ranked.iter().enumerate() {
        let net = &nets[r.index];
        let mut cols = vec![
            (rank + 1).to_string(),
            net.id.clone(),
            csv_text(&net.expression),
            net.preset.clone().unwrap_or_default(),
            net.parameters.join(" "),
            net.island_seed.to_string(),
            r.feasible.to_string(),
            r.pareto_points.to_string(),
            r.hypervolume.map(number).unwrap_or_default(),
            r.hypervolume_share.map(number).unwrap_or_default(),
            r.front_points.to_string(),
            number(share(r.front_points)),
        ];
        cols.extend(
            r.best_change_pct
                .iter()
                .map(|v| v.map(number).unwrap_or_default()),
        );
        match &r.knee {
            Some(k) => {
                cols.push(k.design.clone());
                cols.extend(
                    k.change_pct
                        .iter()
                        .map(|v| v.map(number).unwrap_or_default()),
                );
                cols.push(csv_text(&k.params));
            }
            None => cols.extend(vec![String::new(); objectives.len() + 2]),
        }
        cols.push(r.unconfirmed.map(|n| n.to_string()).unwrap_or_default());
        csv.push_str(&cols.join(","));
        csv.push('\n');
    }
    csv
}

/// The combined front as its files see it: the points, their designs,
/// the islands' confirmations and the knee.
pub(crate) struct Combined<'a> {
    pub nets: &'a [SearchNetwork],
    pub states: &'a [RunState],
    pub front: &'a [(usize, &'a Individual)],
    pub designs: &'a [RowDesigns],
    pub confirmations: &'a [Option<Confirmation>],
    /// Index into `front`.
    pub knee: Option<usize>,
    /// The search's objectives and constraints.
    pub goals: &'a Goals,
}

impl Combined<'_> {
    /// Whether the fronts were confirmed on the reference (a GPU search).
    fn confirmed(&self) -> bool {
        self.confirmations.iter().any(Option::is_some)
    }

    /// The reference's point of front point `k`.
    fn reference(&self, k: usize) -> Option<&ConfirmedPoint> {
        let (n, i) = self.front[k];
        self.confirmations.get(n)?.as_ref()?.point(&i.x)
    }

    /// The islands' front points, those the reference did not confirm
    /// and those with a constraint decided within tolerance.
    fn island_counts(&self) -> (usize, usize, usize) {
        let sum = |f: &dyn Fn(&Confirmation) -> usize| -> usize {
            self.confirmations.iter().flatten().map(f).sum()
        };
        (
            sum(&|c| c.points.len()),
            sum(&Confirmation::unconfirmed),
            sum(&|c| c.within_tolerance(self.goals)),
        )
    }

    /// Points of the combined front the reference did not confirm, and
    /// those with a constraint decided within tolerance.
    fn counts(&self) -> (usize, usize) {
        let refs = || (0..self.front.len()).filter_map(|k| self.reference(k));
        (
            refs().filter(|p| !p.confirmed()).count(),
            refs()
                .filter(|p| !p.within_tolerance(self.goals).is_empty())
                .count(),
        )
    }

    /// combined_pareto.csv: the objectives once, then the other extra
    /// values (the constrained metrics that are not objectives, spreads),
    /// the values as `--params` takes them, the design, the knee and, for
    /// a GPU search, the reference's columns.
    fn csv(&self) -> String {
        let objectives = self.goals.objectives();
        let extras: Vec<(usize, String)> = extra_names(self.states, self.goals)
            .into_iter()
            .enumerate()
            .filter(|(_, n)| !objectives.contains(&n.as_str()))
            .collect();
        let mut csv = String::from("network,expression");
        for o in objectives {
            csv.push_str(&format!(",{o}"));
        }
        csv.push_str(",cv");
        for (_, e) in &extras {
            csv.push_str(&format!(",{e}"));
        }
        csv.push_str(",parameters,design,knee");
        if self.confirmed() {
            for c in design_columns(true, true, self.goals).iter().skip(3) {
                csv.push_str(&format!(",{c}"));
            }
        }
        csv.push('\n');
        for (j, (k, ind)) in self.front.iter().enumerate() {
            let net = &self.nets[*k];
            let mut cols = vec![net.id.clone(), csv_text(&net.expression)];
            cols.extend(ind.f.iter().map(|v| number(*v)));
            cols.push(number(ind.cv));
            cols.extend(
                extras
                    .iter()
                    .map(|(k, _)| ind.extra.get(*k).copied().map(number).unwrap_or_default()),
            );
            cols.push(csv_text(&self.designs[*k].params(&ind.x)));
            cols.push(self.designs[*k].id(&ind.x));
            cols.push(u8::from(self.knee == Some(j)).to_string());
            if self.confirmed() {
                cols.extend(reference_fields(self.reference(j), self.goals));
            }
            csv.push_str(&cols.join(","));
            csv.push('\n');
        }
        csv
    }
}

/// history.csv: every island's generations, generation major.
fn history_csv(nets: &[SearchNetwork], states: &[RunState], gens: usize) -> String {
    let mut csv = String::from("generation,network,evaluations,feasible,hypervolume\n");
    for g in 0..gens {
        for (k, s) in states.iter().enumerate() {
            if let Some(h) = s.history.get(g) {
                csv.push_str(&format!(
                    "{},{},{},{},{}\n",
                    h.generation,
                    nets[k].id,
                    h.evaluations,
                    h.feasible,
                    h.hypervolume.map(number).unwrap_or_default()
                ));
            }
        }
    }
    csv
}

/// run.json: the search's settings, its best networks and its context.
fn run_json(search: &Search, context: &serde_json::Value) -> serde_json::Value {
    let (record, nets, states) = search.parts();
    let (front, ranked, leading, gens) = (search.front, search.ranked, search.leading, search.gens);
    let reference = states.first().map(|s| s.reference_point.clone());
    let best_preset = ranked.iter().find(|r| {
        nets[r.index]
            .preset
            .as_deref()
            .is_some_and(|p| p != "passive")
    });
    let best = ranked.first();
    let entry = |r: &NetworkSummary| {
        json!({
            "id": nets[r.index].id,
            "expression": nets[r.index].expression,
            "preset": nets[r.index].preset,
            "hypervolume": r.hypervolume.map(json_number),
            "hypervolume_share": r.hypervolume_share.map(json_number),
            "front_points": r.front_points,
        })
    };
    json!({
        "kind": "network-search",
        "source": record.source,
        "networks": nets.len(),
        "shard": record.shard,
        "settings": record.settings,
        "seed": record.settings.seed,
        "generations": gens,
        "evaluations": states.iter().map(|s| s.evaluations).sum::<usize>(),
        "lanes_per_generation": nets.len() * record.settings.pop_size,
        "combined_front_points": front.len(),
        "reference_point": reference,
        "best": best.map(entry),
        "best_preset": best_preset.map(entry),
        "hypervolume_over_best_preset": match (best.and_then(|b| b.hypervolume), best_preset.and_then(|b| b.hypervolume)) {
            (Some(a), Some(b)) if b > 0.0 => Some(json_number(a / b)),
            _ => None,
        },
        "leading": leading.iter().map(|&k| json!({"id": nets[k].id, "expression": nets[k].expression,
            "front_points": front.iter().filter(|(n, _)| *n == k).count()})).collect::<Vec<_>>(),
        "knee": search.combined.knee_json(),
        "confirmation": search.combined.confirmed().then(|| {
            let (unconfirmed, within) = search.combined.counts();
            let (island_points, island_unconfirmed, island_within) =
                search.combined.island_counts();
            json!({
                "backend": "cpu",
                "island_points": island_points,
                "island_unconfirmed": island_unconfirmed,
                "island_within_tolerance": island_within,
                "front_points": front.len(),
                "front_unconfirmed": unconfirmed,
                "front_within_tolerance": within,
            })
        }),
        "wall_time_s": search.outcome.wall_time_s,
        "versions": {"isdlab": env!("CARGO_PKG_VERSION")},
        "context": context,
    })
}

impl Combined<'_> {
    /// The combined knee as run.json records it.
    fn knee_json(&self) -> serde_json::Value {
        let Some(j) = self.knee else {
            return serde_json::Value::Null;
        };
        let (k, ind) = self.front[j];
        let c = self.confirmations.get(k).and_then(Option::as_ref);
        let mut v = knee_json(ind, &self.states[k].reference_point, &self.designs[k], c);
        v["network"] = json!(self.nets[k].id);
        v["expression"] = json!(self.nets[k].expression);
        v
    }
}

/// What `isdlab optimize --networks` (and the merge of a search) prints:
/// the ten best-ranked networks with their knees, the knee and
/// confirmation lines (`summary_lines`) and the count, `wall` s and the
/// directory `out` it wrote.
pub fn search_summary(
    outcome: &SearchOutcome,
    out: &Path,
    wall: f64,
    shard: &crate::studies::scan::Shard,
    confirm_wall: Option<f64>,
) -> Result<Vec<String>, OptError> {
    let front = combined_front(&outcome.states);
    let designs = island_designs(&outcome.networks, &outcome.record)?;
    let ranked = summaries(&outcome.states, &front, &designs, &outcome.confirmations);
    let goals = search_goals(&outcome.record)?;
    // One column per objective: the knee's change against passive.
    let heads: Vec<String> = goals
        .objectives()
        .iter()
        .map(|o| format!("{} %", short_name(o)))
        .collect();
    let mut lines = vec![format!(
        "rank  hypervolume   front  {}  preset   expression",
        heads
            .iter()
            .enumerate()
            .map(|(j, h)| if j == 0 {
                format!("knee {h:>5}")
            } else {
                format!("{h:>7}")
            })
            .collect::<Vec<_>>()
            .join(" ")
    )];
    let pct = |v: Option<f64>| v.map(|c| format!("{c:+.2}")).unwrap_or_else(|| "-".into());
    for (k, r) in ranked.iter().take(10).enumerate() {
        let net = &outcome.networks[r.index];
        let knee: Vec<String> = match &r.knee {
            Some(kn) => kn.change_pct.iter().map(|c| pct(*c)).collect(),
            None => vec!["-".into(); heads.len()],
        };
        let knee: Vec<String> = knee
            .iter()
            .enumerate()
            .map(|(j, c)| {
                if j == 0 {
                    format!("{c:>10}")
                } else {
                    format!("{c:>7}")
                }
            })
            .collect();
        lines.push(format!(
            "{:>4}  {:>11}  {:>6}  {}  {:<7}  {}",
            k + 1,
            r.hypervolume
                .map(|v| format!("{v:.4e}"))
                .unwrap_or_else(|| "-".into()),
            r.front_points,
            knee.join(" "),
            net.preset.as_deref().unwrap_or("-"),
            net.expression
        ));
    }
    lines.extend(summary_lines(outcome, confirm_wall)?);
    let evaluations: usize = outcome.states.iter().map(|s| s.evaluations).sum();
    lines.push(format!(
        "isdlab optimize --networks: {} networks{}, {} evaluations, combined front {} points, {:.2} s; wrote {}",
        outcome.networks.len(),
        if shard.count > 1 {
            format!(" (shard {}/{})", shard.index, shard.count)
        } else {
            String::new()
        },
        evaluations,
        front.len(),
        wall,
        out.display()
    ));
    Ok(lines)
}

/// What a search's summary prints of its knee and its confirmation (with
/// the confirmation's wall time where it ran): one line each.
pub(crate) fn summary_lines(
    outcome: &SearchOutcome,
    confirm_wall: Option<f64>,
) -> Result<Vec<String>, OptError> {
    let states = &outcome.states;
    let front = combined_front(states);
    let designs = island_designs(&outcome.networks, &outcome.record)?;
    let knee = combined_knee(states, &front, &outcome.confirmations);
    let goals = search_goals(&outcome.record)?;
    let combined = Combined {
        nets: &outcome.networks,
        states,
        front: &front,
        designs: &designs,
        confirmations: &outcome.confirmations,
        knee,
        goals: &goals,
    };
    let mut lines = Vec::new();
    match knee {
        Some(j) => {
            let (k, ind) = front[j];
            let changes = objective_changes(
                &ind.f,
                &states[k].reference_point,
                false,
                goals.objectives(),
            );
            lines.push(format!(
                "knee: design {} of {} ({}): {}; {}",
                designs[k].id(&ind.x),
                outcome.networks[k].expression,
                outcome.networks[k].id,
                changes.join(", "),
                designs[k].params(&ind.x)
            ));
        }
        None => lines.push("knee: none (no feasible point on the combined front)".into()),
    }
    if combined.confirmed() {
        let (unconfirmed, within) = combined.counts();
        let (total, island_unconfirmed, island_within) = combined.island_counts();
        lines.push(format!(
            "reference (cpu, f64): {island_unconfirmed} of the islands' {total} front points not confirmed, {island_within} with a constraint decided within the cross-check's tolerance; on the combined front {unconfirmed} of {} not confirmed, {within} within tolerance{}",
            front.len(),
            confirm_wall.map(|w| format!(" ({w:.2} s)")).unwrap_or_default()
        ));
    }
    Ok(lines)
}
