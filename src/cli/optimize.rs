//! `isdlab optimize`: a benchmark (`--problem`), the suspension problem of
//! one network (`--topology`) or the topology search (`--networks`).

use std::sync::Arc;

use isdlab::app::optimize::{OptimizeProblem, OptimizeRunOptions, SuspensionRequest};
use isdlab::app::take_out;
use isdlab::model::network::resolve;

use super::args::*;
use super::backend::*;
use super::failure::*;
use super::out::{outln, print_lines};

pub fn optimize(args: OptimizeArgs) -> Result<(), Failure> {
    use isdlab::opt::nsga2::Settings;
    if args.problem.is_some() && args.no_confirm {
        return Err(Failure::input(
            "--no-confirm applies to the suspension problem (--topology, --networks) on the gpu backend",
        ));
    }
    if args.networks.is_none() && (args.shard.is_some() || args.no_support) {
        return Err(Failure::input(
            "--shard and --no-support apply to a network search (--networks)",
        ));
    }
    let problem = OptimizeProblem::of(
        args.problem.as_deref(),
        args.topology.as_deref(),
        args.networks.as_deref(),
    )?;
    let suspension = problem.is_suspension();
    let settings = problem.settings(
        args.pop,
        args.gens,
        Settings {
            seed: args.seed,
            sbx_eta: args.sbx_eta,
            sbx_prob: args.sbx_prob,
            pm_eta: args.pm_eta,
            pm_prob_var: args.pm_prob_var,
            ..Settings::default()
        },
    )?;
    if args.networks.is_some() {
        return super::networks::search(args, settings);
    }
    let start = std::time::Instant::now();
    if !suspension && args.run.monte_carlo_given() {
        return Err(Failure::input(
            "--roads and --perturb apply to the suspension problem (--topology), not to --problem",
        ));
    }
    let mut given = args.run.vehicle_flags_given();
    given.extend(args.goals.objectives.as_ref().map(|_| "--objectives"));
    given.extend(args.goals.constraints.as_ref().map(|_| "--constraints"));
    if !suspension && !given.is_empty() {
        return Err(Failure::input(format!(
            "{} set the suspension problem's run and goals and apply to it (--topology), not to --problem",
            given.join(", ")
        )));
    }
    let (state, lines) = match &args.problem {
        Some(name) => (optimize_benchmark(name, &args, settings)?, Vec::new()),
        None => optimize_suspension(&args, settings)?,
    };
    let wall = start.elapsed().as_secs_f64();
    outln!(
        "{}",
        isdlab::report::optimize::run_line(&state, wall, &args.out)
    )?;
    print_lines(lines)
}

/// How the optimisation of `args` runs, its directory taken.
fn run_options(
    args: &OptimizeArgs,
) -> Result<(OptimizeRunOptions, Option<isdlab::files::DirLock>), Failure> {
    let lock = take_out(&args.out, resume_from(&args.out, args.resume).as_deref())?;
    let opts = OptimizeRunOptions {
        out: args.out.clone(),
        resume: args.resume,
        progress: generation_bar(args.quiet),
        stop: Some(interrupt_flag()),
    };
    Ok((opts, lock))
}

/// `optimize --problem NAME`: a benchmark problem.
fn optimize_benchmark(
    name: &str,
    args: &OptimizeArgs,
    settings: isdlab::opt::nsga2::Settings,
) -> Result<isdlab::opt::nsga2::RunState, Failure> {
    let problem = isdlab::opt::problems::Benchmark::from_name(name)?;
    let (opts, _lock) = run_options(args)?;
    Ok(isdlab::app::optimize::benchmark(problem, settings, opts)?)
}

/// `optimize --topology EXPR`: the suspension problem of one network.
fn optimize_suspension(
    args: &OptimizeArgs,
    settings: isdlab::opt::nsga2::Settings,
) -> Result<(isdlab::opt::nsga2::RunState, Vec<String>), Failure> {
    let (config, mc) = args.run.setup(&args.goals)?;
    let name = args.topology.clone().unwrap_or_default();
    let topology =
        Arc::new(resolve(&name).map_err(|e| Failure::input(format!("--topology: {e}")))?);
    let mut opened = open(args.run.backend(), None, settings.pop_size)?;
    let req = SuspensionRequest {
        config,
        mc,
        topology,
        settings,
        confirm: !args.no_confirm,
    };
    let (opts, _lock) = run_options(args)?;
    let done = isdlab::app::optimize::suspension(req, &mut opened, opts)?;
    Ok((done.state, done.summary))
}

/// The checkpoint an optimisation's `--resume` continues from.
fn resume_from(out: &std::path::Path, resume: bool) -> Option<std::path::PathBuf> {
    resume.then(|| isdlab::opt::run::resume_checkpoint(out))
}
