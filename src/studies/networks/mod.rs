//! The topology search: the suspension problem for many networks at once,
//! each network its own NSGA-II island, the offspring of every island
//! evaluated together as one batch per generation
//! (`isdlab optimize --networks`).
//!
//! Batching does not change results: an island's populations are those of
//! `isdlab optimize --topology EXPR --seed S` with the island's seed `S`
//! (every lane is simulated on its own, so the same lanes give the same
//! results in any batch on the cpu backend). Every island checkpoints
//! after every generation into `networks/ID/checkpoint.partial.json`, the search's
//! record (`search.json`) names the islands and their settings, and a
//! killed search resumes to the same bytes. A shard (`--shard I/N`) runs a
//! deterministic, disjoint part of the networks; `isdlab merge` combines
//! the shards into what one run writes.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::engine::batch::BatchEvaluator;
use crate::files::write_atomic;
use crate::hash::fnv1a;
use crate::model::network::{canonical_key, network_id, Topology};
use crate::model::suspension::network_params;
use crate::opt::nsga2::{Nsga2, RunState, Settings};
use crate::opt::run::{
    checkpoint_json, io, load_checkpoint, resume_checkpoint, CHECKPOINT_PARTIAL,
};
use crate::opt::{OptError, Problem};
use crate::studies::confirm::{front_of, Confirmation, CONFIRMATION_JSON};
use crate::studies::montecarlo::MonteCarlo;
use crate::studies::optimize::{evaluate_together, SuspensionModel, SuspensionProblem};
use crate::studies::scan::Shard;

mod merge;
pub(crate) use merge::{is_search, SearchShards};

/// One network of a search.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SearchNetwork {
    /// Stable id (12 hex digits of the canonical form's hash, indices
    /// ignored): the directory `networks/ID/`.
    pub id: String,
    /// The canonical expression (indexed symbols for enumerated networks).
    pub expression: String,
    /// The name `--topology` takes: the preset's for a listed preset, else
    /// the expression.
    pub topology: String,
    /// The preset it equals, if any.
    pub preset: Option<String>,
    /// The island's optimiser seed (`island_seed`).
    pub island_seed: u64,
    /// Its optimised parameters, in decision-vector order.
    pub parameters: Vec<String>,
}

/// The optimiser seed of a network's island: FNV-1a of the search's seed
/// and the network's canonical form, so that islands differ and a network
/// gets the same seed in every search with the same `--seed`.
pub(crate) fn island_seed(seed: u64, topology: &Topology) -> u64 {
    fnv1a(&format!("{seed}:{}", canonical_key(&topology.network)))
}

impl SearchNetwork {
    /// The search's record of a topology (`preset`: the preset it equals).
    pub(crate) fn new(topology: &Topology, preset: Option<&str>, seed: u64) -> SearchNetwork {
        SearchNetwork {
            id: network_id(&topology.network),
            expression: topology.expression.clone(),
            topology: topology.name.clone(),
            preset: preset.map(str::to_string),
            island_seed: island_seed(seed, topology),
            parameters: network_params(&topology.network)
                .iter()
                .map(|p| p.name.to_string())
                .collect(),
        }
    }
}

/// A whole search's definition.
#[derive(Clone, Debug)]
pub struct SearchSpec {
    /// The base configuration (validated).
    pub config: Config,
    pub road_seed: u64,
    pub mc: MonteCarlo,
    /// Every network of the search, in order (all shards').
    pub networks: Vec<(SearchNetwork, Arc<Topology>)>,
    /// Settings of every island but the seed (each island has its own).
    pub settings: Settings,
    /// What the networks are: the budget (`b=1,k=2,c=2`) or the list.
    pub source: String,
    pub shard: Shard,
}

impl SearchSpec {
    /// This shard's networks: indices [start, end) into `networks`.
    pub fn shard_range(&self) -> (usize, usize) {
        let (a, b) = self.shard.range(self.networks.len() as u64);
        (a as usize, b as usize)
    }

    /// The island settings of network `i`.
    pub(crate) fn island_settings(&self, net: &SearchNetwork) -> Settings {
        Settings {
            seed: net.island_seed,
            ..self.settings.clone()
        }
    }
}

/// The search's record in `search.json`: what defines it (a resume or a
/// merge accepts only the same) and how far it has come.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SearchRecord {
    pub kind: String,
    pub source: String,
    /// Everything that defines every island's values: configuration, road,
    /// Monte Carlo set, backend, settings (but the number of generations)
    /// and the whole network list.
    pub fingerprint: String,
    pub settings: Settings,
    pub networks: Vec<SearchNetwork>,
    /// `I/N`.
    pub shard: String,
    /// This shard's networks: [first, end) of `networks`.
    pub first: usize,
    pub end: usize,
    /// The generation every island of this shard has finished.
    pub generation: usize,
    pub finished: bool,
}

/// What a search's record says of its set-up (the parts of its
/// fingerprint a report reads).
#[derive(Clone, Debug, Deserialize)]
pub(crate) struct SearchIdentity {
    pub config: Config,
    pub monte_carlo: MonteCarlo,
}

impl SearchRecord {
    /// The set-up this record's fingerprint holds.
    pub(crate) fn identity(&self) -> Result<SearchIdentity, OptError> {
        serde_json::from_str(&self.fingerprint).map_err(|e| OptError::Checkpoint {
            path: "search.json".into(),
            message: format!("fingerprint: {e}"),
        })
    }
}

/// The search's fingerprint (see [`SearchRecord::fingerprint`]).
pub(crate) fn search_fingerprint(spec: &SearchSpec, backend: &str) -> String {
    let mut settings = spec.settings.clone();
    settings.generations = 0;
    serde_json::json!({
        "config": spec.config,
        "road_seed": spec.road_seed,
        "monte_carlo": spec.mc,
        "backend": backend,
        "settings": settings,
        "networks": spec.networks.iter().map(|(n, _)| &n.expression).collect::<Vec<_>>(),
    })
    .to_string()
}

/// An island: its network, its problem model and its optimiser.
struct Island {
    net: SearchNetwork,
    model: SuspensionModel,
    nsga: Option<Nsga2>,
}

/// What a search run needs besides its definition.
pub(crate) struct SearchRun {
    pub out: PathBuf,
    pub resume: bool,
    /// Called after every generation with (generation, generations).
    pub progress: Option<Box<dyn FnMut(usize, usize)>>,
    /// Set (e.g. by Ctrl-C) to stop after the current generation, once
    /// every checkpoint is written.
    pub stop: Option<Arc<std::sync::atomic::AtomicBool>>,
}

/// The directory of a network's island.
pub(crate) fn island_dir(out: &Path, id: &str) -> PathBuf {
    out.join("networks").join(id)
}

/// A finished search (this shard's islands), its result files not yet
/// written.
pub struct SearchOutcome {
    pub networks: Vec<SearchNetwork>,
    pub states: Vec<RunState>,
    /// Each island's problem (empty after a merge, which needs none).
    pub models: Vec<SuspensionModel>,
    /// The search's record (not yet marked finished).
    pub record: SearchRecord,
    pub wall_time_s: f64,
    /// Each island's front on the f64 reference, for a search on the GPU
    /// (`confirm_search`); None for each island of a cpu search.
    pub confirmations: Vec<Option<Confirmation>>,
}

/// Every island's confirmation in a search's directory `out` (a GPU
/// search's `networks/ID/confirmation.json`; None where there is none),
/// checked against the island's front; the error names the file.
pub(crate) fn read_confirmations(
    out: &Path,
    networks: &[SearchNetwork],
    states: &[RunState],
) -> Result<Vec<Option<Confirmation>>, String> {
    networks
        .iter()
        .zip(states)
        .map(|(net, state)| {
            let path = island_dir(out, &net.id).join(CONFIRMATION_JSON);
            if std::fs::symlink_metadata(&path).is_err() {
                return Ok(None);
            }
            let text =
                crate::files::read_text(&path).map_err(|e| format!("{}: {e}", path.display()))?;
            Confirmation::from_json_text(&text, &front_of(state))
                .map(Some)
                .map_err(|e| format!("{}: {e}", path.display()))
        })
        .collect()
}

/// Confirms every island's front (its feasible non-dominated set) on
/// `reference`, the cpu backend, in shared batches.
pub(crate) fn confirm_search(
    outcome: &mut SearchOutcome,
    reference: &mut dyn BatchEvaluator,
) -> Result<(), OptError> {
    let models: Vec<&SuspensionModel> = outcome.models.iter().collect();
    let fronts: Vec<Vec<Vec<f64>>> = outcome.states.iter().map(front_of).collect();
    let c = crate::studies::confirm::confirm_fronts(&models, &fronts, reference)?;
    outcome.confirmations = c.into_iter().map(Some).collect();
    Ok(())
}

fn write_record(out: &Path, record: &SearchRecord) -> Result<(), OptError> {
    let path = out.join("search.json");
    let text = serde_json::to_string_pretty(record)? + "\n";
    write_atomic(&path, text.as_bytes()).map_err(io(&path))
}

/// Reads and checks `search.json` against this search: the same
/// definition (only `--gens` may grow).
pub(crate) fn load_record(out: &Path, want: &SearchRecord) -> Result<SearchRecord, OptError> {
    let path = out.join("search.json");
    let fail = |message: String| OptError::Checkpoint {
        path: path.display().to_string(),
        message,
    };
    let text = crate::files::read_text(&path).map_err(|e| fail(e.to_string()))?;
    let rec: SearchRecord = serde_json::from_str(&text).map_err(|e| fail(e.to_string()))?;
    if rec.kind != want.kind {
        return Err(fail(format!(
            "it is a '{}' record, not a network search's",
            rec.kind
        )));
    }
    if rec.fingerprint != want.fingerprint || rec.networks != want.networks {
        return Err(fail("it was written for another network list, configuration, road, Monte Carlo set, backend or optimiser setting; resume with the original settings".into()));
    }
    if rec.shard != want.shard {
        return Err(fail(format!(
            "it is shard {}, not {}",
            rec.shard, want.shard
        )));
    }
    if rec.generation > want.settings.generations {
        return Err(fail(format!(
            "it is at generation {}; --gens {} must be at least that",
            rec.generation, want.settings.generations
        )));
    }
    Ok(rec)
}

/// Runs (or resumes) this shard of the search, checkpointing every island
/// after every generation into `run.out`; the result files are written by
/// [`crate::report::networks`], then [`finish_record`] marks the search
/// finished.
pub(crate) fn run_search(
    spec: &SearchSpec,
    backend: &mut dyn BatchEvaluator,
    passive: crate::engine::metrics::Metrics,
    mut run: SearchRun,
) -> Result<SearchOutcome, OptError> {
    spec.settings.validate()?;
    let start = Instant::now();
    let backend_name = backend.backend_name();
    let (first, end) = spec.shard_range();
    let mut record = SearchRecord {
        kind: "network-search".into(),
        source: spec.source.clone(),
        fingerprint: search_fingerprint(spec, backend_name),
        settings: spec.settings.clone(),
        networks: spec.networks.iter().map(|(n, _)| n.clone()).collect(),
        shard: format!("{}/{}", spec.shard.index, spec.shard.count),
        first,
        end,
        generation: 0,
        finished: false,
    };
    let mut islands = make_islands(spec, passive, backend_name)?;
    // Checks every island's checkpoint before anything is written.
    if run.resume {
        load_record(&run.out, &record)?;
        resume_islands(spec, &mut islands, &run.out, backend)?;
    }
    std::fs::create_dir_all(&run.out).map_err(io(&run.out))?;
    crate::files::remove_stale_temporaries(&run.out);
    for island in &islands {
        crate::files::remove_stale_temporaries(&island_dir(&run.out, &island.net.id));
    }
    write_record(&run.out, &record)?;
    start_fresh_islands(spec, &mut islands, &run.out, backend)?;
    evolve(spec, &mut islands, &mut record, &mut run, backend)?;
    let confirmations = vec![None; islands.len()];
    Ok(SearchOutcome {
        confirmations,
        networks: islands.iter().map(|i| i.net.clone()).collect(),
        states: islands
            .iter()
            .map(|i| i.nsga.as_ref().expect("run").state.clone())
            .collect(),
        models: islands.into_iter().map(|i| i.model).collect(),
        record,
        wall_time_s: start.elapsed().as_secs_f64(),
    })
}

/// This shard's islands, each the suspension problem of its network
/// (robust on the Monte Carlo set where it is statistical), not started.
fn make_islands(
    spec: &SearchSpec,
    passive: crate::engine::metrics::Metrics,
    backend_name: &'static str,
) -> Result<Vec<Island>, OptError> {
    let (first, end) = spec.shard_range();
    spec.networks[first..end]
        .iter()
        .map(|(net, topology)| {
            let mut model = SuspensionModel::new(
                spec.config.clone(),
                topology.clone(),
                spec.road_seed,
                passive,
                backend_name,
            )?;
            if spec.mc.is_statistical() {
                model = model.with_monte_carlo(spec.mc.clone(), passive);
            }
            Ok(Island {
                net: net.clone(),
                model,
                nsga: None,
            })
        })
        .collect()
}

/// Resumes every island that has a checkpoint in `out`.
fn resume_islands(
    spec: &SearchSpec,
    islands: &mut [Island],
    out: &Path,
    backend: &mut dyn BatchEvaluator,
) -> Result<(), OptError> {
    for island in islands {
        let path = resume_checkpoint(&island_dir(out, &island.net.id));
        if !path.exists() {
            continue;
        }
        let settings = spec.island_settings(&island.net);
        let problem = SuspensionProblem::of_model(island.model.clone(), backend);
        let state = load_checkpoint(&path, &problem, &settings)?;
        island.nsga = Some(Nsga2::resume(state)?);
    }
    Ok(())
}

/// Writes an island's checkpoint (after a generation); its result set
/// replaces it by `checkpoint.json`.
fn save_island(out: &Path, island: &Island) -> Result<(), OptError> {
    let dir = island_dir(out, &island.net.id);
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    let path = dir.join(CHECKPOINT_PARTIAL);
    let state = &island
        .nsga
        .as_ref()
        .expect("saved after a generation")
        .state;
    write_atomic(&path, checkpoint_json(state)?.as_bytes()).map_err(io(&path))
}

/// Starts the islands without a checkpoint: their initial populations are
/// one batch.
fn start_fresh_islands(
    spec: &SearchSpec,
    islands: &mut [Island],
    out: &Path,
    backend: &mut dyn BatchEvaluator,
) -> Result<(), OptError> {
    let fresh: Vec<usize> = (0..islands.len())
        .filter(|&i| islands[i].nsga.is_none())
        .collect();
    if fresh.is_empty() {
        return Ok(());
    }
    let mut rngs = Vec::with_capacity(fresh.len());
    let mut xs = Vec::with_capacity(fresh.len());
    for &i in &fresh {
        let problem = SuspensionProblem::of_model(islands[i].model.clone(), backend);
        let (rng, x) = Nsga2::initial(&spec.island_settings(&islands[i].net), &problem.bounds())?;
        rngs.push(rng);
        xs.push(x);
    }
    let models: Vec<&SuspensionModel> = fresh.iter().map(|&i| &islands[i].model).collect();
    let evals = evaluate_together(&models, &xs, backend)?;
    for (((&i, rng), x), e) in fresh.iter().zip(rngs).zip(xs).zip(evals) {
        let problem = SuspensionProblem::of_model(islands[i].model.clone(), backend);
        let nsga = Nsga2::from_initial(
            problem.name(),
            problem.fingerprint(),
            spec.island_settings(&islands[i].net),
            problem.reference_point(),
            rng,
            x,
            e,
        )?;
        islands[i].nsga = Some(nsga);
        save_island(out, &islands[i])?;
    }
    Ok(())
}

/// Generations until every island has them all: each round, one
/// generation of every island that is behind, as one batch, the record
/// and the checkpoints written after it.
fn evolve(
    spec: &SearchSpec,
    islands: &mut [Island],
    record: &mut SearchRecord,
    run: &mut SearchRun,
    backend: &mut dyn BatchEvaluator,
) -> Result<(), OptError> {
    let generations = spec.settings.generations;
    let generation_of = |i: &Island| i.nsga.as_ref().map(|n| n.state.generation).unwrap_or(0);
    loop {
        let lowest = islands
            .iter()
            .map(generation_of)
            .min()
            .unwrap_or(generations);
        record.generation = lowest;
        write_record(&run.out, record)?;
        if let Some(p) = run.progress.as_mut() {
            p(lowest.min(generations), generations);
        }
        if lowest >= generations {
            return Ok(());
        }
        if run
            .stop
            .as_ref()
            .is_some_and(|s| s.load(std::sync::atomic::Ordering::SeqCst))
        {
            return Err(OptError::Interrupted {
                generation: lowest,
                generations,
            });
        }
        let behind: Vec<usize> = (0..islands.len())
            .filter(|&i| generation_of(&islands[i]) == lowest)
            .collect();
        let mut xs = Vec::with_capacity(behind.len());
        for &i in &behind {
            let problem = SuspensionProblem::of_model(islands[i].model.clone(), backend);
            let bounds = problem.bounds();
            let nsga = islands[i].nsga.as_mut().expect("started");
            nsga.state.settings.generations = generations;
            xs.push(nsga.offspring(&bounds));
        }
        let models: Vec<&SuspensionModel> = behind.iter().map(|&i| &islands[i].model).collect();
        let evals = evaluate_together(&models, &xs, backend)?;
        for ((&i, x), e) in behind.iter().zip(xs).zip(evals) {
            islands[i].nsga.as_mut().expect("started").accept(x, e)?;
            save_island(&run.out, &islands[i])?;
        }
    }
}

/// Marks the search finished in `search.json`, once its result files are
/// written (a merge takes only finished shards).
pub(crate) fn finish_record(out: &Path, record: &SearchRecord) -> Result<(), OptError> {
    let mut r = record.clone();
    r.finished = true;
    write_record(out, &r)
}
