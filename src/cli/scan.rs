//! The scan commands: `scan`, `merge` and `slurm-script`.

use super::out::{out, outln};
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use serde_json::json;

use isdlab::model::network::{resolve, PRESET_NAMES};
use isdlab::studies::scan::{run_scan, scan_record, Points, ScanRun, ScanSpec, Shard, ShardSet};

use super::args::{BackendName, MergeArgs, OptimizeArgs, ScanArgs, SlurmScriptArgs};
use super::backend::{interrupt_flag, new_bar, open, take_out};
use super::failure::Failure;
use super::shell::shell_quote;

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
    // The output is not one of the inputs (a merge into its first shard
    // would overwrite what it reads).
    if args.out.exists() {
        let out = std::fs::canonicalize(&args.out).map_err(|e| Failure {
            code: 1,
            message: format!("{}: {e}", args.out.display()),
        })?;
        if let Some(d) = args
            .dirs
            .iter()
            .find(|d| std::fs::canonicalize(d).is_ok_and(|c| c == out))
        {
            return Err(Failure::input(format!(
                "--out {} is one of the shards to merge ({}); merge into a directory of its own",
                args.out.display(),
                d.display()
            )));
        }
    }
    if args
        .dirs
        .first()
        .is_some_and(|d| super::networks::is_search(d))
    {
        return super::networks::merge_search(&args.dirs, &args.out);
    }
    let shards = ShardSet::read(&args.dirs)?;
    let _lock = take_out(&args.out, None)?;
    let mut set = isdlab::files::FileSet::new(&args.out)?;
    let merged = shards.write(&mut set)?;
    let record = isdlab::report::scan::write_report(&args.out, set, merged)?;
    out!("{}", isdlab::report::scan::summary_table(&record))?;
    outln!(
        "isdlab merge: {} shards, {} points; wrote {}",
        args.dirs.len(),
        record.points,
        args.out.display()
    )?;
    Ok(())
}

pub fn slurm_script(args: SlurmScriptArgs) -> Result<(), Failure> {
    let search = check_slurm_args(&args)?;
    let (backend, takes_threads) = probe_task_args(&args, search)?;
    let backend = resolve_backend(backend)?;
    let exe = match &args.isdlab {
        Some(p) => p.clone(),
        None => std::env::current_exe().map_err(|e| Failure {
            code: 1,
            message: format!("locating the isdlab binary: {e}"),
        })?,
    };
    let out = absolute(&args.out);
    // Slurm opens each task's --output file before the task runs: the
    // directory must exist.
    std::fs::create_dir_all(&out).map_err(|e| Failure {
        code: 1,
        message: format!("{}: {e}", out.display()),
    })?;
    let mut s = script_header(&args, &out, &exe, backend, search);
    s.push_str(&task_lines(
        &args,
        &out,
        &exe,
        backend,
        search,
        takes_threads,
    ));
    match &args.write {
        Some(path) => {
            isdlab::files::write_atomic(path, s.as_bytes()).map_err(|e| Failure {
                code: 1,
                message: format!("{}: {e}", path.display()),
            })?;
            outln!(
                "isdlab slurm-script: wrote {} ({} tasks)",
                path.display(),
                args.shards
            )?;
        }
        None => out!("{s}")?,
    }
    Ok(())
}

/// Checks the script's own flags; true when the tasks run a network
/// search (`--command optimize`), false for a scan.
fn check_slurm_args(args: &SlurmScriptArgs) -> Result<bool, Failure> {
    if args.shards == 0 || args.shards > 1_000_000 {
        return Err(Failure::input(format!(
            "--shards {} is out of range: allowed 1 to 1000000",
            args.shards
        )));
    }
    check_script_fields(args)?;
    for forbidden in ["--shard", "--out", "--resume"] {
        if args
            .scan_args
            .iter()
            .any(|a| a == forbidden || a.starts_with(&format!("{forbidden}=")))
        {
            return Err(Failure::input(format!(
                "{forbidden} is set by the script; leave it out of the scan's arguments"
            )));
        }
    }
    match args.command.as_str() {
        "scan" => Ok(false),
        "optimize" => Ok(true),
        other => Err(Failure::input(format!(
            "--command {other} is not allowed: allowed scan, optimize (a network search)"
        ))),
    }
}

/// The script's fields as the script writes them: every value is checked
/// here, since a newline in one would end its `#SBATCH` line and run the
/// rest as a command.
fn check_script_fields(args: &SlurmScriptArgs) -> Result<(), Failure> {
    let plain = |flag: &str, value: &str| -> Result<(), Failure> {
        match value.chars().find(|c| c.is_control()) {
            Some(c) => Err(Failure::input(format!(
                "{flag} '{}' holds a control character ({:?}); allowed printable characters only",
                isdlab::validate::excerpt(&value.escape_debug().to_string(), 80),
                c
            ))),
            None => Ok(()),
        }
    };
    let name = |flag: &str, value: &str, extra: &str| -> Result<(), Failure> {
        plain(flag, value)?;
        let ok = |c: char| c.is_ascii_alphanumeric() || "-_.+".contains(c) || extra.contains(c);
        if value.is_empty() || value.len() > 200 || !value.chars().all(ok) {
            return Err(Failure::input(format!(
                "{flag} '{}' is not allowed: allowed 1 to 200 of letters, digits and -_.+{extra}",
                isdlab::validate::excerpt(value, 80)
            )));
        }
        Ok(())
    };
    name("--job-name", &args.job_name, "")?;
    if let Some(p) = &args.partition {
        name("--partition", p, ",")?;
    }
    if let Some(t) = &args.time {
        plain("--time", t)?;
        if !slurm_time(t) {
            return Err(Failure::input(format!(
                "--time {} is not a Slurm time limit: allowed MINUTES, MINUTES:SECONDS, HOURS:MINUTES:SECONDS, DAYS-HOURS, DAYS-HOURS:MINUTES, DAYS-HOURS:MINUTES:SECONDS (minutes and seconds below 60, hours below 24 after days) or UNLIMITED",
                isdlab::validate::excerpt(t, 80)
            )));
        }
    }
    if let Some(c) = args.cpus_per_task {
        if c == 0 || c > 4096 {
            return Err(Failure::input(format!(
                "--cpus-per-task {c} is out of range: allowed 1 to 4096"
            )));
        }
    }
    if let Some(p) = args.max_parallel {
        if p == 0 || p > args.shards {
            return Err(Failure::input(format!(
                "--max-parallel {p} is out of range: allowed 1 to {} (the number of shards)",
                args.shards
            )));
        }
    }
    // Paths: written quoted where the shell reads them, but in `#SBATCH
    // --output` and comments as they are.
    let path = |flag: &str, p: &Path| -> Result<(), Failure> {
        let text = p.to_str().ok_or_else(|| {
            Failure::input(format!("{flag} {}: the path is not UTF-8", p.display()))
        })?;
        plain(flag, text)?;
        if let Some(c) = text
            .chars()
            .find(|c| c.is_whitespace() || "\"'\\$`".contains(*c))
        {
            return Err(Failure::input(format!(
                "{flag} {text}: the character {c:?} cannot be written into a Slurm script's #SBATCH lines; choose a path without spaces, quotes, backslashes, $ or `"
            )));
        }
        Ok(())
    };
    // As the script writes it: made absolute.
    path("--out", &absolute(&args.out))?;
    if let Some(p) = &args.isdlab {
        path("--isdlab", p)?;
    }
    for a in &args.scan_args {
        plain("the scan's arguments:", a)?;
    }
    if let Some(w) = &args.write {
        if w.is_dir() {
            return Err(Failure::input(format!(
                "--write {} is a directory; give the script's file name",
                w.display()
            )));
        }
    }
    Ok(())
}

/// Whether `t` is one of Slurm's time-limit forms.
fn slurm_time(t: &str) -> bool {
    if matches!(t, "UNLIMITED" | "INFINITE" | "unlimited" | "infinite") {
        return true;
    }
    let number = |s: &str| -> Option<u64> {
        (!s.is_empty() && s.len() <= 9 && s.bytes().all(|b| b.is_ascii_digit()))
            .then(|| s.parse().ok())
            .flatten()
    };
    let below = |s: &str, limit: u64| number(s).filter(|v| *v < limit);
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, t),
    };
    let parts: Vec<&str> = rest.split(':').collect();
    match (days, parts.as_slice()) {
        (None, [m]) => number(m).is_some(),
        (None, [m, s]) => number(m).is_some() && below(s, 60).is_some(),
        (None, [h, m, s]) => {
            number(h).is_some() && below(m, 60).is_some() && below(s, 60).is_some()
        }
        (Some(d), [h]) => number(d).is_some() && below(h, 24).is_some(),
        (Some(d), [h, m]) => {
            number(d).is_some() && below(h, 24).is_some() && below(m, 60).is_some()
        }
        (Some(d), [h, m, s]) => {
            number(d).is_some()
                && below(h, 24).is_some()
                && below(m, 60).is_some()
                && below(s, 60).is_some()
        }
        _ => false,
    }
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

/// The script's `#SBATCH` lines and the comment that says how to merge.
fn script_header(
    args: &SlurmScriptArgs,
    out: &Path,
    exe: &Path,
    backend: &str,
    search: bool,
) -> String {
    let n = args.shards;
    let mut s = String::from("#!/bin/bash\n");
    s.push_str(&format!(
        "#SBATCH --job-name={}\n",
        shell_quote(&args.job_name)
    ));
    match args.max_parallel {
        Some(p) => s.push_str(&format!("#SBATCH --array=1-{n}%{p}\n")),
        None => s.push_str(&format!("#SBATCH --array=1-{n}\n")),
    }
    s.push_str(&format!(
        "#SBATCH --output={}/slurm-%A_%a.out\n",
        out.display()
    ));
    if let Some(p) = &args.partition {
        s.push_str(&format!("#SBATCH --partition={}\n", shell_quote(p)));
    }
    if let Some(t) = &args.time {
        s.push_str(&format!("#SBATCH --time={}\n", shell_quote(t)));
    }
    if let Some(c) = args.cpus_per_task {
        s.push_str(&format!("#SBATCH --cpus-per-task={c}\n"));
    }
    s.push_str(&format!(
        "#\n# isdlab {what} in {n} shards: task I runs shard I/{n} into {out}/shard-I.\n\
         # A requeued task resumes from its last checkpoint; one that had finished\n\
         # returns at once. Every task runs --backend {backend}. When every task is\n\
         # done, combine them (the result is what one unsharded run writes):\n\
         #   {exe} merge {out}/shard-* --out {out}/merged\n\
         # or submit the merge after the array: sbatch --dependency=afterok:JOBID --wrap \"...\"\n\
         set -euo pipefail\n",
        exe = shell_quote(&exe.display().to_string()),
        out = out.display(),
        backend = backend,
        what = if search {
            "optimize --networks"
        } else {
            "scan"
        },
    ));
    s
}

/// The task's lines: its output directory, whether it resumes, and the
/// command.
fn task_lines(
    args: &SlurmScriptArgs,
    out: &Path,
    exe: &Path,
    backend: &str,
    search: bool,
    takes_threads: bool,
) -> String {
    let n = args.shards;
    let mut s = format!(
        "OUT={}/shard-${{SLURM_ARRAY_TASK_ID}}\n",
        shell_quote(&out.display().to_string())
    );
    // A checkpoint resumes; a finished shard, resumed, returns at once
    // without computing anything again (a task requeued after it finished).
    let marker = if search {
        "[ -f \"$OUT/search.json\" ]".to_string()
    } else {
        "[ -f \"$OUT/scan.progress.json\" ] || [ -f \"$OUT/scan.json\" ]".to_string()
    };
    s.push_str(&format!(
        "RESUME=\"\"\nif {marker}; then RESUME=--resume; fi\n"
    ));
    let mut scan_args: Vec<String> = without_backend(&args.scan_args)
        .iter()
        .map(|a| shell_quote(a))
        .collect();
    scan_args.extend(["--backend".to_string(), shell_quote(backend)]);
    if takes_threads && backend == "cpu" {
        scan_args.push("${SLURM_CPUS_PER_TASK:+--threads \"$SLURM_CPUS_PER_TASK\"}".into());
    }
    let quiet = if args.scan_args.iter().any(|a| a == "--quiet") {
        ""
    } else {
        " --quiet"
    };
    s.push_str(&format!(
        "{} {} {}{quiet} --shard \"${{SLURM_ARRAY_TASK_ID}}/{n}\" --out \"$OUT\" $RESUME\n",
        shell_quote(&exe.display().to_string()),
        if search { "optimize" } else { "scan" },
        scan_args.join(" ")
    ));
    s
}

/// The arguments without `--backend X` (or `--backend=X`).
fn without_backend(args: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    let mut skip = false;
    for a in args {
        if skip {
            skip = false;
        } else if a == "--backend" {
            skip = true;
        } else if !a.starts_with("--backend=") {
            out.push(a.clone());
        }
    }
    out
}

fn absolute(p: &Path) -> std::path::PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir()
            .map(|d| d.join(p))
            .unwrap_or_else(|_| p.to_path_buf())
    }
}
