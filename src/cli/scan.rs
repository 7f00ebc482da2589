//! The scan commands: `scan`, `merge` and `slurm-script`.

use super::out::{out, outln};
use std::sync::Arc;
use std::time::Instant;

use serde_json::json;

use isdlab::model::network::{resolve, PRESET_NAMES};
use isdlab::studies::scan::{run_scan, scan_record, Points, ScanRun, ScanSpec, Shard};

use super::args::{BackendName, MergeArgs, OptimizeArgs, ScanArgs, SlurmScriptArgs};
use super::backend::{interrupt_flag, new_bar, open, take_out};
use super::failure::Failure;
use isdlab::app::merge::Merged;
use isdlab::app::slurm::{absolute, SlurmError, SlurmRequest, TaskCommand};

/// The topologies of `--topology` (comma separated), default passive and L1–L8.
pub fn topologies(
    list: Option<&str>,
) -> Result<Vec<Arc<isdlab::model::network::Topology>>, Failure> {
    let names: Vec<String> = match list {
        Some(l) => l
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(str::to_string)
            .collect(),
        None => PRESET_NAMES.iter().map(|s| s.to_string()).collect(),
    };
    if names.is_empty() {
        return Err(Failure::input("--topology: the list is empty"));
    }
    let topologies: Vec<Arc<isdlab::model::network::Topology>> = names
        .iter()
        .map(|n| {
            resolve(n)
                .map(Arc::new)
                .map_err(|e| Failure::input(format!("--topology {n}: {e}")))
        })
        .collect::<Result<_, _>>()?;
    // Each topology once: a repeat would give duplicate rows.
    for (k, t) in topologies.iter().enumerate() {
        if let Some(j) = topologies[..k].iter().position(|u| u.name == t.name) {
            return Err(Failure::input(format!(
                "--topology: {} is listed twice (entries {} and {}); list each topology once",
                t.name,
                j + 1,
                k + 1
            )));
        }
    }
    Ok(topologies)
}

/// Builds the spec of `isdlab scan` from its arguments.
pub fn scan_spec(args: &ScanArgs) -> Result<ScanSpec, Failure> {
    let cfg = args.run.load_config(args.params.as_deref())?;
    cfg.validate()?;
    let points = match (&args.inertance, &args.grid, &args.points) {
        (Some(i), None, None) => Points::inertance(i)?,
        (None, Some(g), None) => Points::grid(g)?,
        (None, None, Some(p)) => Points::from_csv(p)?,
        (None, None, None) => {
            return Err(Failure::input(
                "give one of --inertance START:END:COUNT, --grid NAME=START:END:COUNT,... or --points FILE.csv",
            ))
        }
        _ => {
            return Err(Failure::input(
                "give only one of --inertance, --grid and --points",
            ))
        }
    };
    // A parameter the points set cannot also be fixed by --params.
    if let Some(p) = &args.params {
        let set: Vec<(&str, String)> = match &points {
            Points::Grid(axes) => axes
                .iter()
                .flat_map(|a| {
                    let flag = if args.inertance.is_some() {
                        "--inertance".to_string()
                    } else {
                        format!("--grid {}", a.label)
                    };
                    a.params.iter().map(move |n| (n.as_str(), flag.clone()))
                })
                .collect(),
            Points::List { params, file, .. } => params
                .iter()
                .map(|n| (n.as_str(), format!("--points {file}")))
                .collect(),
        };
        for (name, _) in super::run::parse_assignments(p, "--params")? {
            if let Some((_, by)) = set.iter().find(|(n, _)| *n == name) {
                return Err(Failure::input(format!(
                    "--params {name}: {name} is set by {by}; leave it out of --params"
                )));
            }
        }
    }
    let shard = match &args.shard {
        Some(s) => Shard::parse(s)?,
        None => Shard::WHOLE,
    };
    let spec = ScanSpec {
        mc: args.run.monte_carlo(cfg.road.seed)?,
        config: cfg,
        topologies: topologies(args.topology.as_deref())?,
        points,
        shard,
    };
    spec.validate()?;
    Ok(spec)
}

pub fn scan(args: ScanArgs) -> Result<(), Failure> {
    if let Some(t) = args.threads {
        let cores = isdlab::engine::open::available_cpus();
        if t == 0 || t > 4 * cores {
            return Err(Failure::input(format!(
                "--threads {t} is out of range: allowed 1 to {}",
                4 * cores
            )));
        }
    }
    if let Some(b) = args.batch {
        if b == 0 || b > 4_194_304 {
            return Err(Failure::input(format!(
                "--batch {b} is out of range: allowed 1 to 4194304"
            )));
        }
    }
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
    let lanes = args.batch.unwrap_or(match backend.adapter() {
        Some(_) => 16_384,
        None => 512 * backend.cores().unwrap_or(1).max(1),
    });
    // Without perturbations every realisation of a point shares its batch.
    let batch_points = if spec.mc.perturb.is_empty() {
        (lanes / spec.mc.roads).max(1)
    } else {
        lanes
    };
    let backend_json = match backend.adapter() {
        None => json!({"name": "cpu", "device": backend.device()}),
        Some(a) => json!({"name": "gpu", "adapter": a}),
    };
    let backend_name = backend.name();
    let (start, end) = spec.range();
    let bar = if args.quiet { None } else { new_bar("scan") };
    if let Some(b) = &bar {
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{prefix} {pos}/{len} points [{bar:40}] {per_sec} eta {eta}",
        ) {
            b.set_style(style.progress_chars("=> "));
        }
    }
    let progress: Option<Box<dyn FnMut(u64, u64)>> = bar.clone().map(|b| {
        Box::new(move |done: u64, total: u64| {
            b.set_length(total);
            b.set_position(done);
        }) as Box<dyn FnMut(u64, u64)>
    });
    let started = Instant::now();
    let outcome = run_scan(
        &spec,
        backend.evaluator(),
        backend_name,
        ScanRun {
            out: args.out.clone(),
            resume: args.resume,
            batch_points,
            progress,
            stop: Some(interrupt_flag()),
        },
    )?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if !outcome.ran {
        outln!(
            "isdlab scan: {} is already complete (fingerprint {}); nothing to resume",
            args.out.display(),
            outcome.fingerprint
        )?;
        return Ok(());
    }
    let wall = started.elapsed().as_secs_f64();
    let mut record = scan_record(&spec, &outcome, backend_json, outcome.wall_time_s);
    let set = isdlab::studies::scan::finished_rows(&args.out, spec.samples_header().is_some())?;
    record.seal(&set)?;
    let record = isdlab::report::scan::write_report(&args.out, set, record)?;
    let points = end - start;
    let shard = if spec.shard == Shard::WHOLE {
        String::new()
    } else {
        format!(" (shard {}/{})", spec.shard.index, spec.shard.count)
    };
    out!("{}", isdlab::report::scan::summary_table(&record))?;
    outln!(
        "isdlab scan: {points} points{shard} × {} realisation(s) on {backend_name} in {wall:.2} s ({:.1} points/s); wrote {}",
        spec.mc.roads,
        points as f64 / wall.max(1e-9),
        args.out.display()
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
        None => std::env::current_exe().map_err(|e| Failure {
            code: 1,
            message: format!("locating the isdlab binary: {e}"),
        })?,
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
    if let Some(w) = args.write.as_ref().filter(|w| w.is_dir()) {
        return Err(Failure::input(format!(
            "--write {} is a directory; give the script's file name",
            w.display()
        )));
    }
    let (backend, takes_threads) = probe_task_args(&args, command == TaskCommand::Search)?;
    req.backend = resolve_backend(backend)?.to_string();
    req.takes_threads = takes_threads;
    // Slurm opens each task's --output file before the task runs: the
    // directory must exist.
    std::fs::create_dir_all(&req.out).map_err(|e| Failure {
        code: 1,
        message: format!("{}: {e}", req.out.display()),
    })?;
    let script = req.script();
    match &args.write {
        Some(path) => {
            isdlab::files::write_atomic(path, script.as_bytes()).map_err(|e| Failure {
                code: 1,
                message: format!("{}: {e}", path.display()),
            })?;
            outln!(
                "isdlab slurm-script: wrote {} ({} tasks)",
                path.display(),
                args.shards
            )?;
        }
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
    let chosen = open(BackendName::Auto, None, 1024)?.name();
    eprintln!(
        "isdlab: --backend auto chose {chosen} on this machine; every task runs --backend {chosen}"
    );
    Ok(chosen)
}
