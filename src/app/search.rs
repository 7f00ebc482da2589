//! `isdlab optimize --networks`: the topology search over every network of
//! an element budget (or a list), one NSGA-II island per network, with its
//! passive reference, its confirmation on the f64 reference for a GPU
//! search, and its result files.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use super::AppError;
use crate::config::Config;
use crate::engine::open::{open_backend, Backend, BackendKind};
use crate::engine::state::NET_MAX;
use crate::model::network::{
    canonical_key, enumerate, preset_of, resolve, Budget, EnumerateError, Topology, MAX_LISTING,
    MAX_NETWORKS,
};
use crate::opt::nsga2::Settings;
use crate::studies::montecarlo::MonteCarlo;
use crate::studies::networks::{
    confirm_search, finish_record, run_search, SearchNetwork, SearchOutcome, SearchRun, SearchSpec,
};
use crate::studies::optimize::passive_reference;
use crate::studies::scan::Shard;

/// An enumeration error, named by the flag the user typed (`--elements`
/// or `--networks`) and its text.
pub(crate) fn enumerate_error(flag: &str, text: &str, e: EnumerateError) -> AppError {
    AppError::Input(match e {
        EnumerateError::TooMany { count, bound, .. } if flag == "--elements" => {
            if bound < MAX_LISTING {
                format!("--elements {text} gives {count} networks, more than --max {bound}; lower a count, or raise --max (at most {MAX_LISTING})")
            } else {
                format!("--elements {text} gives {count} networks, more than --max {bound}, the largest listing; lower a count")
            }
        }
        EnumerateError::TooMany { count, bound, .. } => format!(
            "{flag} {text} gives {count} networks, more than a search takes ({bound}); lower a count"
        ),
        e => format!("{flag}: {e}"),
    })
}

/// The networks of `--networks`: a budget (`b=1,k=2,c=2`, `support`: with
/// the supporting spring K) or a list of presets and expressions, in a
/// stable order, with the preset each equals.
pub(crate) fn search_networks(
    text: &str,
    support: bool,
) -> Result<Vec<(Topology, Option<&'static str>)>, AppError> {
    let input = AppError::Input;
    let out: Vec<(Topology, Option<&'static str>)> = if text.contains('=') {
        let named = |e| enumerate_error("--networks", text, e);
        let budget = Budget::parse(text).map_err(named)?;
        enumerate(budget, support, MAX_NETWORKS)
            .map_err(named)?
            .into_iter()
            .map(|e| {
                if e.order > NET_MAX {
                    return Err(input(format!(
                        "--networks {text}: network {} has {} states; the engine simulates at most {NET_MAX} per corner: lower a count",
                        e.expression, e.order
                    )));
                }
                Ok((
                    Topology {
                        name: e.expression.clone(),
                        expression: e.expression.clone(),
                        network: e.network,
                    },
                    e.preset,
                ))
            })
            .collect::<Result<_, _>>()?
    } else {
        let mut out: Vec<(Topology, Option<&'static str>)> = Vec::new();
        for item in text.split(',').map(str::trim) {
            if item.is_empty() {
                return Err(input(format!(
                    "--networks '{text}': an empty entry; give presets and expressions separated by commas, or a budget such as b=1,k=2,c=2"
                )));
            }
            let t = resolve(item).map_err(|e| input(format!("--networks: {e}")))?;
            let key = canonical_key(&t.network);
            if let Some((other, _)) = out.iter().find(|(o, _)| canonical_key(&o.network) == key) {
                return Err(input(format!(
                    "--networks: '{}' and '{}' are the same network; give each once",
                    other.name, t.name
                )));
            }
            let preset = preset_of(&t.network);
            out.push((t, preset));
        }
        out
    };
    if out.is_empty() {
        return Err(input(format!("--networks '{text}' names no network")));
    }
    Ok(out)
}

/// A search's definition, before anything runs.
#[derive(Clone, Debug)]
pub struct SearchRequest {
    /// `--networks`: a budget or a list.
    pub networks: String,
    /// A budget's networks with the supporting spring K (`--no-support`
    /// leaves it out).
    pub support: bool,
    /// The base configuration (validated) and its Monte Carlo set.
    pub config: Config,
    pub mc: MonteCarlo,
    /// Every island's settings (each island's seed derives from
    /// `settings.seed`).
    pub settings: Settings,
    pub shard: Shard,
}

/// The search's specification: its networks, each with its island's
/// seed and id, checked.
pub fn search_spec(r: &SearchRequest) -> Result<SearchSpec, AppError> {
    // The islands' objectives and constraints, checked before any run.
    crate::studies::goals::Goals::of_config(&r.config)?;
    let budget = r.networks.contains('=');
    if !r.support && !budget {
        return Err(AppError::Input(
            "--no-support applies to a --networks budget (b=…,k=…,c=…), not to a list".into(),
        ));
    }
    let networks = search_networks(&r.networks, r.support)?
        .into_iter()
        .map(|(t, preset)| (SearchNetwork::new(&t, preset, r.settings.seed), Arc::new(t)))
        .collect::<Vec<_>>();
    let mut ids: Vec<&str> = networks.iter().map(|(n, _)| n.id.as_str()).collect();
    ids.sort_unstable();
    if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
        return Err(AppError::Input(format!(
            "--networks: two networks share the id {}; this is a hash collision, please report it",
            w[0]
        )));
    }
    let source = match (budget, r.support) {
        (true, false) => format!("{} (no support)", r.networks.trim()),
        _ => r.networks.trim().to_string(),
    };
    Ok(SearchSpec {
        road_seed: r.config.road.seed,
        config: r.config.clone(),
        mc: r.mc.clone(),
        networks,
        settings: r.settings.clone(),
        source,
        shard: r.shard,
    })
}

/// How a search runs: where, from where, and what it reports.
pub struct SearchRunOptions {
    pub out: PathBuf,
    /// Continue from the checkpoints in `out`.
    pub resume: bool,
    /// Confirm a GPU search's fronts on the f64 reference.
    pub confirm: bool,
    /// Called after every generation with (generation, generations).
    pub progress: Option<Box<dyn FnMut(usize, usize)>>,
    /// Set to stop after the current generation, every checkpoint
    /// written.
    pub stop: Option<Arc<AtomicBool>>,
}

/// A finished search.
pub struct SearchDone {
    pub outcome: SearchOutcome,
    /// The wall time of the confirmation, s (a GPU search's).
    pub confirm_wall_s: Option<f64>,
}

/// Runs (or resumes) the search of `spec` on `backend` with its passive
/// reference, confirms a GPU search's fronts on the cpu backend, and
/// writes every island's files, the search's files and its finished
/// record into `opts.out` (taken by the caller).
pub fn run(
    spec: &SearchSpec,
    backend: &mut Backend,
    opts: SearchRunOptions,
) -> Result<SearchDone, AppError> {
    let (first, end) = spec.shard_range();
    let lanes = (end - first) * spec.settings.pop_size;
    let on_gpu = backend.adapter().is_some();
    let backend_context = backend.context();
    let evaluator = backend.evaluator();
    let passive = passive_reference(&spec.config, &spec.mc, evaluator)?;
    let mut context = serde_json::json!({
        "kind": "network-search",
        "source": spec.source,
        "maneuver": spec.config.maneuver.kind.name(),
        "road_seed": spec.road_seed,
        "backend": backend_context,
        "config": spec.config,
        "passive": passive.to_json(),
    });
    if spec.mc.is_statistical() {
        context["monte_carlo"] = serde_json::json!(spec.mc);
    }
    let run = SearchRun {
        out: opts.out.clone(),
        resume: opts.resume,
        progress: opts.progress,
        stop: opts.stop,
    };
    let mut outcome = run_search(spec, evaluator, passive, run)?;
    let mut confirm_wall_s = None;
    if on_gpu && opts.confirm {
        let started = std::time::Instant::now();
        let mut cpu = open_backend(BackendKind::Cpu, None, None, lanes.max(1))?;
        confirm_search(&mut outcome, cpu.evaluator())?;
        let wall = started.elapsed().as_secs_f64();
        outcome.wall_time_s += wall;
        confirm_wall_s = Some(wall);
        if let Some(c) = outcome.confirmations.iter().flatten().next() {
            context["reference_passive"] = c.passive.to_json();
        }
    }
    let out = &opts.out;
    crate::report::networks::write_island_results(out, &outcome, &context, backend.evaluator())?;
    crate::report::networks::write_search_results(out, &outcome, &context)?;
    finish_record(out, &outcome.record)?;
    Ok(SearchDone {
        outcome,
        confirm_wall_s,
    })
}
