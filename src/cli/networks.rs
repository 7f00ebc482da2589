//! `isdlab networks` (the listing of every network within a budget),
//! `isdlab optimize --networks` (the topology search) and the merge of a
//! sharded search.

use super::out::{outln, print_lines};
use std::path::Path;

use isdlab::app::search::{SearchRequest, SearchRunOptions};
use isdlab::app::take_out;
use isdlab::opt::nsga2::Settings;
use isdlab::studies::networks::{SearchOutcome, SearchSpec};
use isdlab::studies::scan::Shard;

use super::args::*;
use super::backend::*;
use super::failure::*;

pub fn networks(args: NetworksArgs) -> Result<(), Failure> {
    let list = isdlab::app::inspect::networks(&args.elements, !args.no_support, args.max)?;
    if args.json {
        outln!("{}", list.json_text())?;
    } else if args.csv {
        print_lines(list.csv_lines())?;
        eprintln!("{} networks", list.networks.len());
    } else {
        print_lines(list.table_lines())?;
    }
    Ok(())
}

/// The search's definition from optimize's arguments.
pub fn search_spec(args: &OptimizeArgs, settings: &Settings) -> Result<SearchSpec, Failure> {
    let (config, mc) = args.run.setup(&args.goals)?;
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
    let done = isdlab::app::search::run(
        &spec,
        &mut opened,
        SearchRunOptions {
            out: args.out.clone(),
            resume: args.resume,
            confirm: !args.no_confirm,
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
    let summary =
        isdlab::report::networks::search_summary(outcome, out, wall, shard, confirm_wall)?;
    print_lines(summary)
}
