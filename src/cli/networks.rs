//! `isdlab networks` (the listing of every network within a budget),
//! `isdlab optimize --networks` (the topology search) and the merge of a
//! sharded search.

use super::out::outln;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde_json::json;

use isdlab::engine::batch::BatchEvaluator;
use isdlab::engine::state::NET_MAX;
use isdlab::model::network::{
    canonical_key, enumerate, preset_of, resolve, Budget, Enumerated, Topology, MAX_LISTING,
    MAX_NETWORKS,
};
use isdlab::model::suspension::network_params;
use isdlab::opt::nsga2::{RunState, Settings};
use isdlab::studies::networks::{
    finish_record, island_dir, run_search, SearchNetwork, SearchOutcome, SearchRecord, SearchRun,
    SearchSpec,
};
use isdlab::studies::scan::Shard;

use super::args::*;
use super::backend::*;
use super::failure::*;

/// An enumeration error, named by the flag the user typed (`--elements`
/// or `--networks`) and its text.
fn enumerate_error(flag: &str, text: &str, e: isdlab::model::network::EnumerateError) -> Failure {
    use isdlab::model::network::EnumerateError;
    match e {
        EnumerateError::TooMany { count, bound, .. } if flag == "--elements" => {
            Failure::input(if bound < MAX_LISTING {
                format!("--elements {text} gives {count} networks, more than --max {bound}; lower a count, or raise --max (at most {MAX_LISTING})")
            } else {
                format!("--elements {text} gives {count} networks, more than --max {bound}, the largest listing; lower a count")
            })
        }
        EnumerateError::TooMany { count, bound, .. } => Failure::input(format!(
            "{flag} {text} gives {count} networks, more than a search takes ({bound}); lower a count"
        )),
        e => Failure::input(format!("{flag}: {e}")),
    }
}

fn parameters_of(e: &Enumerated) -> Vec<String> {
    network_params(&e.network)
        .iter()
        .map(|p| p.name.to_string())
        .collect()
}

pub fn networks(args: NetworksArgs) -> Result<(), Failure> {
    let named = |e| enumerate_error("--elements", &args.elements, e);
    let budget = Budget::parse(&args.elements).map_err(named)?;
    if !(1..=MAX_LISTING).contains(&args.max) {
        return Err(Failure::input(format!(
            "--max {} is out of range: allowed 1 to {MAX_LISTING} (a listing of that many holds under 1 GiB)",
            args.max
        )));
    }
    let support = !args.no_support;
    let list = enumerate(budget, support, args.max).map_err(named)?;
    let with = if support {
        "with the supporting spring K"
    } else {
        "without the supporting spring"
    };
    if args.json {
        let nets: Vec<serde_json::Value> = list
            .iter()
            .map(|e| {
                json!({
                    "id": e.id,
                    "expression": e.expression,
                    "preset": e.preset,
                    "states": e.order,
                    "elements": e.elements,
                    "parameters": parameters_of(e),
                })
            })
            .collect();
        // Written by hand so that the count comes last.
        let nets = serde_json::to_string_pretty(&nets)
            .unwrap_or_default()
            .replace('\n', "\n  ");
        outln!(
            "{{\n  \"budget\": {},\n  \"support\": {support},\n  \"networks\": {nets},\n  \"count\": {}\n}}",
            json!(budget.to_text()),
            list.len()
        )?;
    } else if args.csv {
        outln!("id,expression,preset,states,elements,parameters")?;
        for e in &list {
            outln!(
                "{},{},{},{},{},{}",
                e.id,
                isdlab::studies::scan::csv_text(&e.expression),
                e.preset.unwrap_or(""),
                e.order,
                e.elements,
                parameters_of(e).join(" ")
            )?;
        }
        eprintln!("{} networks", list.len());
    } else {
        let width = list
            .iter()
            .map(|e| e.expression.chars().count())
            .max()
            .unwrap_or(10)
            .max(10);
        outln!(
            "{:<12}  {:>6}  {:<7}  {:<width$}  parameters",
            "id",
            "states",
            "preset",
            "expression"
        )?;
        for e in &list {
            outln!(
                "{:<12}  {:>6}  {:<7}  {:<width$}  {}",
                e.id,
                e.order,
                e.preset.unwrap_or("-"),
                e.expression,
                parameters_of(e).join(" ")
            )?;
        }
        outln!(
            "{} networks within b={}, k={}, c={}, {with}",
            list.len(),
            budget.inerters,
            budget.springs,
            budget.dampers
        )?;
    }
    Ok(())
}

/// The networks of `--networks`: a budget or a list, in a stable order,
/// with the preset each equals.
pub fn search_networks(
    text: &str,
    support: bool,
) -> Result<Vec<(Topology, Option<&'static str>)>, Failure> {
    let looks_like_budget = text.contains('=');
    let out: Vec<(Topology, Option<&'static str>)> = if looks_like_budget {
        let named = |e| enumerate_error("--networks", text, e);
        let budget = Budget::parse(text).map_err(named)?;
        enumerate(budget, support, MAX_NETWORKS)
            .map_err(named)?
            .into_iter()
            .map(|e| {
                if e.order > NET_MAX {
                    return Err(Failure::input(format!(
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
                return Err(Failure::input(format!(
                    "--networks '{text}': an empty entry; give presets and expressions separated by commas, or a budget such as b=1,k=2,c=2"
                )));
            }
            let t = resolve(item).map_err(|e| Failure::input(format!("--networks: {e}")))?;
            let key = canonical_key(&t.network);
            if let Some((other, _)) = out.iter().find(|(o, _)| canonical_key(&o.network) == key) {
                return Err(Failure::input(format!(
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
        return Err(Failure::input(format!(
            "--networks '{text}' names no network"
        )));
    }
    Ok(out)
}

/// The search's definition from optimize's arguments.
pub fn search_spec(args: &OptimizeArgs, settings: &Settings) -> Result<SearchSpec, Failure> {
    let text = args.networks.clone().unwrap_or_default();
    if args.no_support && !text.contains('=') {
        return Err(Failure::input(
            "--no-support applies to a --networks budget (b=…,k=…,c=…), not to a list",
        ));
    }
    let (config, mc) = args.run.setup(None)?;
    let road_seed = config.road.seed;
    let shard = match &args.shard {
        Some(s) => Shard::parse(s)?,
        None => Shard::WHOLE,
    };
    let networks = search_networks(&text, !args.no_support)?
        .into_iter()
        .map(|(t, preset)| (SearchNetwork::new(&t, preset, settings.seed), Arc::new(t)))
        .collect::<Vec<_>>();
    let mut ids: Vec<&str> = networks.iter().map(|(n, _)| n.id.as_str()).collect();
    ids.sort_unstable();
    if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
        return Err(Failure::input(format!(
            "--networks: two networks share the id {}; this is a hash collision, please report it",
            w[0]
        )));
    }
    let source = if text.contains('=') {
        format!(
            "{}{}",
            text.trim(),
            if args.no_support { " (no support)" } else { "" }
        )
    } else {
        text.trim().to_string()
    };
    Ok(SearchSpec {
        config,
        road_seed,
        mc,
        networks,
        settings: settings.clone(),
        source,
        shard,
    })
}

/// `isdlab optimize --networks`.
pub fn search(args: OptimizeArgs, settings: Settings) -> Result<(), Failure> {
    if args.problem.is_some() || args.topology.is_some() {
        return Err(Failure::input(
            "give one of --problem, --topology and --networks",
        ));
    }
    let start = std::time::Instant::now();
    let spec = search_spec(&args, &settings)?;
    let record = args.out.join("search.json");
    let _lock = take_out(&args.out, args.resume.then_some(record.as_path()))?;
    let (first, end) = spec.shard_range();
    let lanes = (end - first) * settings.pop_size;
    let mut opened = open(args.run.backend(), None, lanes.max(1))?;
    let backend_name = backend_context(&opened);
    let on_gpu = opened.adapter().is_some();
    let backend: &mut dyn BatchEvaluator = opened.evaluator();
    let passive = if spec.mc.is_statistical() {
        isdlab::studies::optimize::passive_mean(&spec.config, &spec.mc, backend)?
    } else {
        isdlab::studies::optimize::passive_metrics(&spec.config, spec.road_seed, backend)?
    };
    let mut context = json!({
        "kind": "network-search",
        "source": spec.source,
        "maneuver": spec.config.maneuver.kind.name(),
        "road_seed": spec.road_seed,
        "backend": backend_name,
        "config": spec.config,
        "passive": passive.to_json(),
    });
    if spec.mc.is_statistical() {
        context["monte_carlo"] = json!(spec.mc);
    }
    let run = SearchRun {
        out: args.out.clone(),
        resume: args.resume,
        context,
        progress: generation_bar(args.quiet),
        stop: Some(interrupt_flag()),
    };
    let mut context = run.context.clone();
    let mut outcome = run_search(&spec, backend, passive, run)?;
    let mut confirm_wall = None;
    if on_gpu && !args.no_confirm {
        let started = std::time::Instant::now();
        let mut cpu = open(BackendName::Cpu, None, lanes.max(1))?;
        isdlab::studies::networks::confirm_search(&mut outcome, cpu.evaluator())?;
        let wall = started.elapsed().as_secs_f64();
        outcome.wall_time_s += wall;
        confirm_wall = Some(wall);
        if let Some(c) = outcome.confirmations.iter().flatten().next() {
            context["reference_passive"] = c.passive.to_json();
        }
    }
    isdlab::report::networks::write_island_results(&args.out, &outcome, &context, backend)?;
    isdlab::report::networks::write_search_results(&args.out, &outcome, &context)?;
    finish_record(&args.out, &outcome.record)?;
    print_summary(
        &outcome,
        &args.out,
        start.elapsed().as_secs_f64(),
        &spec.shard,
        confirm_wall,
    )?;
    Ok(())
}

fn print_summary(
    outcome: &SearchOutcome,
    out: &Path,
    wall: f64,
    shard: &Shard,
    confirm_wall: Option<f64>,
) -> Result<(), Failure> {
    use isdlab::report::networks::{island_designs, summaries, summary_lines};
    let front = isdlab::report::networks::combined_front(&outcome.states);
    let designs = island_designs(&outcome.networks, &outcome.record)?;
    let ranked = summaries(&outcome.states, &front, &designs, &outcome.confirmations);
    outln!("rank  hypervolume   front  knee BA %  RA %    PA %    preset   expression")?;
    let pct = |v: Option<f64>| v.map(|c| format!("{c:+.2}")).unwrap_or_else(|| "-".into());
    for (k, r) in ranked.iter().take(10).enumerate() {
        let net = &outcome.networks[r.index];
        let knee: Vec<String> = match &r.knee {
            Some(kn) => kn.change_pct.iter().map(|c| pct(*c)).collect(),
            None => vec!["-".into(); 3],
        };
        outln!(
            "{:>4}  {:>11}  {:>6}  {:>9} {:>7} {:>7}  {:<7}  {}",
            k + 1,
            r.hypervolume
                .map(|v| format!("{v:.4e}"))
                .unwrap_or_else(|| "-".into()),
            r.front_points,
            knee[0],
            knee[1],
            knee[2],
            net.preset.as_deref().unwrap_or("-"),
            net.expression
        )?;
    }
    for line in summary_lines(outcome, confirm_wall)? {
        outln!("{line}")?;
    }
    let evaluations: usize = outcome.states.iter().map(|s| s.evaluations).sum();
    outln!(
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
    )?;
    Ok(())
}

fn fail(path: &Path, message: impl std::fmt::Display) -> Failure {
    Failure::input(format!("{}: {message}", path.display()))
}

/// A shard's record, once a commit a crash interrupted there is finished.
fn read_record(dir: &Path) -> Result<SearchRecord, Failure> {
    isdlab::files::settle_for_reading(dir).map_err(Failure::input)?;
    let path = dir.join("search.json");
    let text = isdlab::files::read_text(&path).map_err(|e| fail(&path, e))?;
    serde_json::from_str(&text)
        .map_err(|e| fail(&path, format!("not a network search's record: {e}")))
}

/// Whether `dir` holds a network search (its `search.json`).
pub fn is_search(dir: &Path) -> bool {
    dir.join("search.json").exists()
}

/// `isdlab merge` of a sharded network search: every shard of one search
/// once, finished; writes exactly what the unsharded search writes (but
/// the wall time).
pub fn merge_search(dirs: &[PathBuf], out: &Path) -> Result<(), Failure> {
    let records: Vec<SearchRecord> = dirs
        .iter()
        .map(|d| read_record(d))
        .collect::<Result<_, _>>()?;
    check_search_shards(dirs, &records)?;
    let first = &records[0];
    let n = first.networks.len();
    let (states, wall, context) = island_states(dirs, &records)?;
    let generation = states.iter().map(|s| s.generation).min().unwrap_or(0);
    let _lock = take_out(out, None)?;
    copy_island_files(dirs, &records, out)?;
    let record = SearchRecord {
        shard: "1/1".into(),
        first: 0,
        end: n,
        generation,
        finished: false,
        ..first.clone()
    };
    let confirmations =
        isdlab::studies::networks::read_confirmations(out, &first.networks, &states)
            .map_err(Failure::input)?;
    let outcome = SearchOutcome {
        networks: first.networks.clone(),
        states,
        models: Vec::new(),
        record,
        wall_time_s: wall,
        confirmations,
    };
    isdlab::report::networks::write_search_results(out, &outcome, &context)?;
    finish_record(out, &outcome.record)?;
    print_summary(&outcome, out, wall, &Shard::WHOLE, None)?;
    outln!(
        "isdlab merge: {} shards of a network search; wrote {}",
        dirs.len(),
        out.display()
    )?;
    Ok(())
}

/// What merge reads of a shard's run.json.
#[derive(serde::Deserialize)]
struct ShardRun {
    wall_time_s: f64,
    context: serde_json::Value,
}

/// Every shard of one search once, each finished and holding its part of
/// the split.
fn check_search_shards(dirs: &[PathBuf], records: &[SearchRecord]) -> Result<(), Failure> {
    let first = &records[0];
    let count = Shard::parse(&first.shard)
        .map_err(|e| fail(&dirs[0], e))?
        .count;
    let mut seen: Vec<Option<PathBuf>> = vec![None; count as usize];
    for (dir, r) in dirs.iter().zip(records) {
        if r.fingerprint != first.fingerprint
            || r.networks != first.networks
            || r.settings != first.settings
        {
            return Err(fail(
                dir,
                format!("it is a shard of another search than {}", dirs[0].display()),
            ));
        }
        let shard = Shard::parse(&r.shard).map_err(|e| fail(dir, e))?;
        let (a, b) = shard.range(first.networks.len() as u64);
        if (r.first, r.end) != (a as usize, b as usize) {
            return Err(fail(
                dir,
                format!(
                    "shard {} holds networks {}..{}, not the {a}..{b} of its split",
                    r.shard, r.first, r.end
                ),
            ));
        }
        if shard.count != count {
            return Err(fail(
                dir,
                format!(
                    "it is shard {} of a split into {}, not {count}",
                    r.shard, shard.count
                ),
            ));
        }
        if !r.finished {
            return Err(fail(
                dir,
                format!(
                    "shard {} is unfinished (generation {}); run it to the end (--resume) first",
                    r.shard, r.generation
                ),
            ));
        }
        if let Some(other) = &seen[shard.index as usize - 1] {
            return Err(fail(
                dir,
                format!(
                    "shard {} is given twice (also {})",
                    r.shard,
                    other.display()
                ),
            ));
        }
        seen[shard.index as usize - 1] = Some(dir.clone());
    }
    if let Some(i) = seen.iter().position(Option::is_none) {
        return Err(Failure::input(format!(
            "shard {}/{count} is missing",
            i + 1
        )));
    }
    Ok(())
}

/// Every island's final state (its checksum and generation checked), the
/// shards' summed wall time and the search's context.
fn island_states(
    dirs: &[PathBuf],
    records: &[SearchRecord],
) -> Result<(Vec<RunState>, f64, serde_json::Value), Failure> {
    let first = &records[0];
    let n = first.networks.len();
    let mut states: Vec<Option<RunState>> = vec![None; n];
    let mut wall: f64 = 0.0;
    let mut context = serde_json::Value::Null;
    for (dir, r) in dirs.iter().zip(records) {
        for (k, slot) in states.iter_mut().enumerate().take(r.end).skip(r.first) {
            let id = &first.networks[k].id;
            let src = island_dir(dir, id);
            isdlab::files::settle_for_reading(&src).map_err(Failure::input)?;
            let path = src.join("checkpoint.json");
            let text = isdlab::files::read_text(&path).map_err(|e| fail(&path, e))?;
            let state: RunState = serde_json::from_str(&text).map_err(|e| fail(&path, e))?;
            if state.checksum != isdlab::opt::run::checksum(&state) {
                return Err(fail(&path, "its checksum does not match its contents"));
            }
            if state.generation != r.generation {
                return Err(fail(
                    &path,
                    format!(
                        "it is at generation {}, the shard at {}",
                        state.generation, r.generation
                    ),
                ));
            }
            *slot = Some(state);
        }
        let run_path = dir.join("run.json");
        let run: ShardRun = isdlab::files::read_text(&run_path)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .ok_or_else(|| {
                fail(
                    &run_path,
                    "missing, or without wall_time_s and context; the shard did not finish",
                )
            })?;
        wall += run.wall_time_s;
        context = run.context;
    }
    let states: Vec<RunState> = states
        .into_iter()
        .enumerate()
        .map(|(k, s)| {
            s.ok_or_else(|| {
                Failure::input(format!("network {} is in no shard", first.networks[k].id))
            })
        })
        .collect::<Result<_, _>>()?;
    Ok((states, wall, context))
}

/// Each island's files, copied byte for byte.
fn copy_island_files(
    dirs: &[PathBuf],
    records: &[SearchRecord],
    out: &Path,
) -> Result<(), Failure> {
    let first = &records[0];
    for (dir, r) in dirs.iter().zip(records) {
        for net in &first.networks[r.first..r.end] {
            let id = &net.id;
            let (src, dst) = (island_dir(dir, id), island_dir(out, id));
            std::fs::create_dir_all(&dst).map_err(|e| fail(&dst, e))?;
            let entries = std::fs::read_dir(&src).map_err(|e| fail(&src, e))?;
            let mut names: Vec<String> = entries
                .flatten()
                .map(|e| e.file_name().to_string_lossy().to_string())
                // Temporaries left out; the list of what the island's run
                // wrote comes along with its files.
                .filter(|n| !n.starts_with('.') || n == isdlab::files::MANIFEST)
                .collect();
            names.sort();
            for name in names {
                let bytes =
                    std::fs::read(src.join(&name)).map_err(|e| fail(&src.join(&name), e))?;
                isdlab::files::write_atomic(&dst.join(&name), &bytes)
                    .map_err(|e| fail(&dst.join(&name), e))?;
            }
        }
    }
    Ok(())
}
