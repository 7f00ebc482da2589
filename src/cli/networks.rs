//! `isdlab networks` (the listing of every network within a budget),
//! `isdlab optimize --networks` (the topology search) and the merge of a
//! sharded search.

use super::out::outln;
use std::path::Path;

use serde_json::json;

use isdlab::app::search::{enumerate_error, SearchRequest, SearchRunOptions};
use isdlab::model::network::{enumerate, Budget, Enumerated, MAX_LISTING};
use isdlab::model::suspension::network_params;
use isdlab::opt::nsga2::Settings;
use isdlab::studies::networks::{SearchOutcome, SearchSpec};
use isdlab::studies::scan::Shard;

use super::args::*;
use super::backend::*;
use super::failure::*;

fn parameters_of(e: &Enumerated) -> Vec<String> {
    network_params(&e.network)
        .iter()
        .map(|p| p.name.to_string())
        .collect()
}

pub fn networks(args: NetworksArgs) -> Result<(), Failure> {
    let named = |e| Failure::from(enumerate_error("--elements", &args.elements, e));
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

/// The search's definition from optimize's arguments.
pub fn search_spec(args: &OptimizeArgs, settings: &Settings) -> Result<SearchSpec, Failure> {
    let (config, mc) = args.run.setup(None)?;
    let shard = match &args.shard {
        Some(s) => Shard::parse(s)?,
        None => Shard::WHOLE,
    };
    Ok(isdlab::app::search::search_spec(&SearchRequest {
        networks: args.networks.clone().unwrap_or_default(),
        support: !args.no_support,
        config,
        mc,
        settings: settings.clone(),
        shard,
    })?)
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
    let context = backend_context(&opened);
    let done = isdlab::app::search::run(
        &spec,
        &mut opened,
        SearchRunOptions {
            out: args.out.clone(),
            resume: args.resume,
            confirm: !args.no_confirm,
            backend_context: context,
            progress: generation_bar(args.quiet),
            stop: Some(interrupt_flag()),
        },
    )?;
    print_summary(
        &done.outcome,
        &args.out,
        start.elapsed().as_secs_f64(),
        &spec.shard,
        done.confirm_wall_s,
    )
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
