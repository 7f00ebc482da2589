//! The scan commands: `scan`, `merge` and `slurm-script`.

use super::out::{out, outln};
use isdlab::engine::BatchEvaluator as _;
use std::time::Instant;

use isdlab::studies::scan::{ScanSpec, Shard};

use super::args::{BackendName, MergeArgs, OptimizeArgs, ScanArgs, SlurmScriptArgs};
use isdlab::app::take_out;

use super::backend::{interrupt_flag, mover, open, styled_bar};
use super::failure::Failure;
use isdlab::app::merge::Merged;
use isdlab::app::scan::{PointsSource, ScanRequest, ScanRunOptions};
use isdlab::app::slurm::{absolute, SlurmError, SlurmRequest, TaskCommand};

/// Builds the spec of `isdlab scan` from its arguments.
pub fn scan_spec(args: &ScanArgs) -> Result<ScanSpec, Failure> {
    let config = args
        .run
        .load_config(args.params.as_deref(), Some(&args.goals))?;
    config.validate()?;
    let points = PointsSource::of(
        args.inertance.as_deref(),
        args.grid.as_deref(),
        args.points.as_deref(),
    )?;
    let params = super::run::assignments(args.params.as_deref(), "--params")?;
    let shard = match &args.shard {
        Some(s) => Shard::parse(s)?,
        None => Shard::WHOLE,
    };
    Ok(isdlab::app::scan::scan_spec(ScanRequest {
        config,
        params,
        points,
        topologies: args.topology.clone(),
        monte_carlo: args.run.monte_carlo_flags(),
        shard,
    })?)
}

pub fn scan(args: ScanArgs) -> Result<(), Failure> {
    isdlab::app::scan::check_run_flags(args.threads, args.batch)?;
    let spec = scan_spec(&args)?;
    let progress = [
        isdlab::studies::scan::PROGRESS,
        isdlab::studies::scan::SCAN_JSON,
    ]
    .map(|n| args.out.join(n))
    .into_iter()
    .find(|p| p.exists())
    .unwrap_or_else(|| args.out.join(isdlab::studies::scan::PROGRESS));
    let _lock = take_out(&args.out, args.resume.then_some(progress.as_path()))?;
    let mut backend = open(args.run.backend(), args.threads, 16_384)?;
    let backend_name = backend.backend_name();
    let bar = match args.quiet {
        true => None,
        false => styled_bar(
            "scan",
            "{prefix} {pos}/{len} points [{bar:40}] {per_sec} eta {eta}",
        ),
    };
    let progress = bar
        .clone()
        .map(|b| Box::new(mover(b)) as Box<dyn FnMut(u64, u64)>);
    let started = Instant::now();
    let done = isdlab::app::scan::run(
        &spec,
        &mut backend,
        ScanRunOptions {
            out: args.out.clone(),
            resume: args.resume,
            batch: args.batch,
            progress,
            stop: Some(interrupt_flag()),
        },
    )?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let Some(record) = done.record else {
        outln!(
            "isdlab scan: {} is already complete (fingerprint {}); nothing to resume",
            args.out.display(),
            done.fingerprint
        )?;
        return Ok(());
    };
    let wall = started.elapsed().as_secs_f64();
    out!("{}", isdlab::report::scan::summary_table(&record))?;
    outln!(
        "{}",
        isdlab::report::scan::run_line(&spec, backend_name, wall, &args.out)
    )?;
    Ok(())
}

pub fn merge(args: MergeArgs) -> Result<(), Failure> {
    match isdlab::app::merge::merge(&args.dirs, &args.out)? {
        Merged::Scan(record) => {
            out!("{}", isdlab::report::scan::summary_table(&record))?;
            outln!(
                "isdlab merge: {} shards, {} points; wrote {}",
                args.dirs.len(),
                record.points,
                args.out.display()
            )?;
        }
        Merged::Search(outcome) => {
            super::networks::print_summary(
                &outcome,
                &args.out,
                outcome.wall_time_s,
                &Shard::WHOLE,
                None,
            )?;
            outln!(
                "isdlab merge: {} shards of a network search; wrote {}",
                args.dirs.len(),
                args.out.display()
            )?;
        }
    }
    Ok(())
}

pub fn slurm_script(args: SlurmScriptArgs) -> Result<(), Failure> {
    let input = |e: SlurmError| Failure::input(e.0);
    let command = TaskCommand::parse(&args.command).map_err(input)?;
    let isdlab = match &args.isdlab {
        Some(p) => p.clone(),
        None => std::env::current_exe()
            .map_err(|e| Failure::failed(format!("locating the isdlab binary: {e}")))?,
    };
    let mut req = SlurmRequest {
        command,
        task_args: args.scan_args.clone(),
        shards: args.shards,
        out: absolute(&args.out),
        isdlab,
        job_name: args.job_name.clone(),
        partition: args.partition.clone(),
        time: args.time.clone(),
        cpus_per_task: args.cpus_per_task,
        max_parallel: args.max_parallel,
        backend: String::new(),
        takes_threads: false,
    };
    req.check().map_err(input)?;
    isdlab::app::slurm::check_destination(args.write.as_deref())?;
    let (backend, takes_threads) = probe_task_args(&args, command == TaskCommand::Search)?;
    req.backend = resolve_backend(backend)?.to_string();
    req.takes_threads = takes_threads;
    let script = req.write(args.write.as_deref())?;
    match &args.write {
        Some(path) => outln!(
            "isdlab slurm-script: wrote {} ({} tasks)",
            path.display(),
            args.shards
        )?,
        None => out!("{script}")?,
    }
    Ok(())
}

/// The tasks' arguments must make a valid scan (or search): checked now,
/// not on the cluster. Returns their backend and whether the script may
/// pass `--threads` (a scan that does not set it).
fn probe_task_args(args: &SlurmScriptArgs, search: bool) -> Result<(BackendName, bool), Failure> {
    use clap::Parser;
    let mut argv = vec!["isdlab".to_string()];
    argv.extend(args.scan_args.iter().cloned());
    argv.extend(["--out".into(), args.out.display().to_string()]);
    argv.extend(["--shard".into(), format!("1/{}", args.shards)]);
    let what = if search { "the search's" } else { "the scan's" };
    // clap's message on one line, without its "error:" and its pointer
    // to --help (the tasks' help is not this command's).
    let parse_error = |e: clap::Error| {
        let text = e.to_string();
        let lines: Vec<&str> = text
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with("For more information"))
            .collect();
        let message = lines.join(" ");
        let message = message.strip_prefix("error: ").unwrap_or(&message);
        Failure::input(format!("{what} arguments: {message}"))
    };
    if search {
        #[derive(clap::Parser)]
        struct Probe {
            #[command(flatten)]
            optimize: OptimizeArgs,
        }
        let probe = Probe::try_parse_from(&argv).map_err(parse_error)?.optimize;
        if probe.networks.is_none() {
            return Err(Failure::input(
                "the search's arguments need --networks (a budget such as b=1,k=2,c=2, or a list)",
            ));
        }
        let settings = isdlab::opt::nsga2::Settings {
            pop_size: probe.pop.unwrap_or(200),
            generations: probe.gens.unwrap_or(100),
            seed: probe.seed,
            ..Default::default()
        };
        settings.validate()?;
        super::networks::search_spec(&probe, &settings)?;
        Ok((probe.run.backend(), false))
    } else {
        #[derive(clap::Parser)]
        struct Probe {
            #[command(flatten)]
            scan: ScanArgs,
        }
        let probe = Probe::try_parse_from(&argv).map_err(parse_error)?.scan;
        scan_spec(&probe)?;
        Ok((probe.run.backend(), probe.threads.is_none()))
    }
}

/// One backend for every task: `auto` is resolved here, once, and the
/// script names the result (a node that calibrates for itself could
/// choose another, and a merge refuses a mixed set).
fn resolve_backend(backend: BackendName) -> Result<&'static str, Failure> {
    if backend != BackendName::Auto {
        return Ok(backend.name());
    }
    let chosen = open(BackendName::Auto, None, 1024)?.backend_name();
    eprintln!(
        "isdlab: --backend auto chose {chosen} on this machine; every task runs --backend {chosen}"
    );
    Ok(chosen)
}
