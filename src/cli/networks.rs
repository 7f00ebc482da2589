//! `isdlab networks` (the listing of every network within a budget),
//! `isdlab optimize --networks` (the topology search) and the merge of a
//! sharded search.

use super::out::outln;
use std::path::Path;
use std::sync::Arc;

use serde_json::json;

use isdlab::engine::batch::BatchEvaluator;
use isdlab::engine::state::NET_MAX;
use isdlab::model::network::{
    canonical_key, enumerate, preset_of, resolve, Budget, Enumerated, Topology, MAX_LISTING,
    MAX_NETWORKS,
};
use isdlab::model::suspension::network_params;
use isdlab::opt::nsga2::Settings;
use isdlab::studies::networks::{
    finish_record, run_search, SearchNetwork, SearchOutcome, SearchRun, SearchSpec,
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

pub fn print_summary(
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
