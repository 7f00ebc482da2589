//! The commands: each turns its arguments into library calls and prints.

use super::out::{out, outln};
use std::sync::Arc;

use serde_json::json;

use isdlab::config::{Config, Overrides};
use isdlab::engine::gpu::GpuBackend;
use isdlab::engine::open::Backend;
use isdlab::model::network::{resolve, ElementValues};
use isdlab::studies::simulate::{
    run_monte_carlo, run_simulation, run_simulation_gpu, SimulationRequest,
};

use super::args::*;
use super::backend::*;
use super::failure::*;
use super::run::parse_assignments;

pub fn simulate(args: SimulateArgs) -> Result<(), Failure> {
    use isdlab::studies::design::{check_rerun, Conditions, Design};
    use isdlab::studies::simulate::simulation_design_id;
    if args.every == 0 {
        return Err(Failure::input("--every 0 is out of range: allowed ≥ 1"));
    }
    let design = match &args.design {
        Some(path) => {
            if args.run.config.is_some() {
                return Err(Failure::input(
                    "--design carries the configuration it was found under; give either --design or --config",
                ));
            }
            Some(Design::load(path)?)
        }
        None => None,
    };
    let overrides = args.run.overrides(None)?;
    // The run's configuration, and the configuration's own values (the base
    // that --compare runs at, the passive reference of every study).
    let (mut cfg, mut base, values_from) = match &design {
        Some(d) => {
            let (mut c, mut b) = (d.config(), d.conditions.config.clone());
            overrides.apply(&mut c)?;
            overrides.apply(&mut b)?;
            (c, b, "the design's values".to_string())
        }
        None => (
            args.run.load_config(args.params.as_deref())?,
            args.run.load_config(None)?,
            if args.params.is_some() {
                "--params on the configuration's values".to_string()
            } else {
                "the configuration's values".to_string()
            },
        ),
    };
    let seed = cfg.road.seed;
    let topology = match &design {
        Some(d) => d.topology()?,
        None => {
            let name = args
                .topology
                .clone()
                .or_else(|| cfg.topology.clone())
                .unwrap_or_else(|| "passive".into());
            let t = resolve(&name).map_err(|e| Failure::input(format!("--topology: {e}")))?;
            cfg.topology = Some(name);
            t
        }
    };
    cfg.validate()?;
    let compare = match &args.compare {
        Some(c) => Some(Arc::new(
            resolve(c).map_err(|e| Failure::input(format!("--compare: {e}")))?,
        )),
        None => None,
    };
    // The conditions of the run, before --compare-params changes the base.
    let conditions_config = base.clone();
    let compare_from = match &args.compare_params {
        Some(p) => {
            for (name, value) in parse_assignments(p, "--compare-params")? {
                base.suspension
                    .set(&name, value)
                    .map_err(|e| Failure::input(format!("--compare-params: {e}")))?;
            }
            "--compare-params on the configuration's values"
        }
        None => "the configuration's values",
    };
    base.validate()?;
    let mc = match &design {
        Some(d) if !args.run.monte_carlo_given() => {
            let mut mc = d.conditions.mc.clone();
            mc.road_seed_base = seed;
            mc.validate()?;
            mc
        }
        _ => args.run.monte_carlo(seed)?,
    };
    // A design's values sit on top of each realisation's, as its row's did.
    let on_top = design.as_ref().map(Design::set_values).unwrap_or_default();
    let on_top_params: Vec<_> = on_top.iter().map(|(p, _)| *p).collect();
    let backend_name = match (&design, args.run.backend) {
        (_, Some(b)) => b,
        (Some(d), None) if d.backend == "gpu" => BackendName::Gpu,
        _ => BackendName::Cpu,
    };
    let req = SimulationRequest {
        config: cfg,
        topology: Arc::new(topology),
        road_seed: seed,
        record_every: args.out.as_ref().map(|_| args.every),
    };
    let lanes_hint = if mc.is_statistical() { mc.roads } else { 1 };
    let mut backend = open(backend_name, None, lanes_hint).map_err(|f| match &design {
        Some(d) if args.run.backend.is_none() => Failure {
            message: format!(
                "{} (the design's row came from the {} backend; --backend cpu re-runs it on the reference)",
                f.message, d.backend
            ),
            ..f
        },
        _ => f,
    })?;
    let run = |req: SimulationRequest,
               on_top: &[(&'static isdlab::model::suspension::SuspensionParam, f64)],
               backend: &mut Backend|
     -> Result<_, Failure> {
        let mut out = match backend {
            Backend::Cpu(_) => run_simulation(req)?,
            Backend::Gpu(g) => run_simulation_gpu(req, g)?,
        };
        if mc.is_statistical() {
            let started = std::time::Instant::now();
            out.monte_carlo = Some(run_monte_carlo(
                &out.request.config,
                out.request.topology.clone(),
                &mc,
                on_top,
                backend.evaluator(),
            )?);
            out.wall_time_s += started.elapsed().as_secs_f64();
        }
        Ok(out)
    };
    let mut out = run(req.clone(), &on_top, &mut backend)?;
    out.config_file = args
        .run
        .config
        .as_ref()
        .map(|p| isdlab::config::ConfigSource::of(p).describe())
        .or_else(|| {
            args.design
                .as_ref()
                .map(|p| format!("{} (a design file)", p.display()))
        });
    out.values_from = values_from;
    out.design_id = simulation_design_id(
        &out.request.config,
        &out.request.topology,
        &mc,
        &on_top_params,
    );
    if let (Some(d), Some(path)) = (&design, &args.design) {
        let rerun = match &out.monte_carlo {
            Some(m) => isdlab::engine::metrics::Metrics::from_array(std::array::from_fn(|k| {
                m.summaries[k].mean
            })),
            None => out.result.metrics,
        };
        out.rerun = Some(check_rerun(
            d,
            &path.display().to_string(),
            &rerun,
            &Conditions::new(&conditions_config, &mc),
            out.backend,
        ));
    }
    if let Some(c) = compare {
        let mut other_cfg = base.clone();
        other_cfg.topology = Some(c.name.clone());
        let other = SimulationRequest {
            config: other_cfg,
            topology: c,
            ..req
        };
        let mut o = run(other, &[], &mut backend)?;
        o.values_from = compare_from.to_string();
        o.design_id = simulation_design_id(&o.request.config, &o.request.topology, &mc, &[]);
        out.compare = Some(Box::new(o));
    }
    if let Some(dir) = &args.out {
        let _lock = take_out(dir, None)?;
        isdlab::report::simulate::write_simulation(&out, dir).map_err(|e| Failure {
            code: 1,
            message: format!("writing {e}"),
        })?;
    }
    if args.json {
        outln!("{}", out.to_json())?;
    } else {
        out!("{}", out.table())?;
        if let Some(dir) = &args.out {
            outln!("wrote {}", dir.display())?;
        }
    }
    Ok(())
}

pub fn topology(args: TopologyArgs) -> Result<(), Failure> {
    let topology = resolve(&args.name).map_err(|e| Failure::input(e.to_string()))?;
    // The front axle's defaults (the suspension-parameter table).
    let mut v: ElementValues =
        isdlab::engine::lane::axle_values(&isdlab::config::SuspensionParams::default(), true);
    let mut spring_set = false;
    if let Some(p) = &args.params {
        for (name, value) in parse_assignments(p, "--params")? {
            match name.as_str() {
                "K" => v.support_spring = value,
                "k" => {
                    v.spring = value;
                    spring_set = true
                }
                "c" => v.damper = value,
                "b" => v.inerter = value,
                _ => {
                    return Err(Failure::input(format!(
                        "--params: unknown element '{name}'; allowed: K, k, c, b"
                    )))
                }
            }
        }
    }
    if !spring_set {
        v.spring = v.support_spring;
    }
    let y = topology
        .network
        .admittance(&v)
        .map_err(|e| Failure::input(e.to_string()))?;
    if args.json {
        let j = json!({
            "name": topology.name,
            "expression": topology.expression,
            "numerator": y.numerator,
            "denominator": y.denominator,
            "params": {"K": v.support_spring, "k": v.spring, "c": v.damper, "b": v.inerter},
        });
        outln!("{j}")?;
    } else {
        outln!("{} = {}", topology.name, topology.expression)?;
        outln!(
            "K = {} N/m, k = {} N/m, c = {} N·s/m, b = {} kg",
            v.support_spring,
            v.spring,
            v.damper,
            v.inerter
        )?;
        outln!("Y(s) = N(s)/D(s), descending powers of s")?;
        outln!("  N: {:?}", y.numerator)?;
        outln!("  D: {:?}", y.denominator)?;
    }
    Ok(())
}

/// A comma-separated list of positive integers within `lo..=hi`.
pub fn parse_counts(text: &str, flag: &str, lo: usize, hi: usize) -> Result<Vec<usize>, Failure> {
    let mut out = Vec::new();
    for part in text.split(',').map(str::trim) {
        let n: usize = part.parse().map_err(|_| {
            Failure::input(format!(
                "{flag}: '{part}' is not a count; allowed: comma-separated integers {lo} to {hi}"
            ))
        })?;
        if n < lo || n > hi {
            return Err(Failure::input(format!(
                "{flag}: {n} is out of range: allowed {lo} to {hi}"
            )));
        }
        out.push(n);
    }
    Ok(out)
}

pub fn bench(args: BenchArgs) -> Result<(), Failure> {
    use isdlab::studies::bench::{bench_backend, BenchReport, BenchSettings, Machine};
    let sizes = parse_counts(&args.lanes, "--lanes", 1, 10_000_000)?;
    let cores = isdlab::studies::bench::available_cpus();
    if let Some(t) = args.threads {
        if t == 0 || t > 4 * cores {
            return Err(Failure::input(format!(
                "--threads {t} is out of range: allowed 1 to {} (4 × the {cores} cores)",
                4 * cores
            )));
        }
    }
    if args.repeat == 0 || args.repeat > 1000 {
        return Err(Failure::input(format!(
            "--repeat {} is out of range: allowed 1 to 1000",
            args.repeat
        )));
    }
    let overrides = Overrides {
        maneuver: Some(args.maneuver.kind().name().to_string()),
        duration: args.duration,
        dt: args.dt,
        ..Overrides::default()
    };
    let cfg = Config::load(None, &overrides)?;
    cfg.validate()?;
    let topologies = match &args.networks {
        Some(text) => super::networks::search_networks(text, true)?
            .into_iter()
            .map(|(t, _)| Arc::new(t))
            .collect(),
        None => Vec::new(),
    };
    let settings = BenchSettings {
        sizes: sizes.clone(),
        repeat: args.repeat,
        seed: args.seed,
        topologies,
    };
    let mut report = BenchReport {
        machine: Machine::probe(),
        maneuver: cfg.maneuver.kind.name().to_string(),
        duration_s: cfg.maneuver.duration(),
        dt: cfg.integrator.dt,
        repeat: args.repeat,
        seed: args.seed,
        networks: args.networks.clone().unwrap_or_else(|| "presets".into()),
        network_count: if settings.topologies.is_empty() {
            isdlab::model::network::PRESET_NAMES.len()
        } else {
            settings.topologies.len()
        },
        results: Vec::new(),
        ratio_gpu_cpu: Default::default(),
    };
    let largest = sizes.iter().copied().max().unwrap_or(1);
    for &name in &args.backend {
        let mut backend = open(name, args.threads, largest)?;
        if let Some(a) = backend.adapter() {
            report.machine.adapter = Some(a.clone());
        }
        let label = format!("bench {}", backend.name());
        show_progress(&mut backend, &label);
        let (bname, device, cores) = (backend.name(), backend.device(), backend.cores());
        let results = bench_backend(backend.evaluator(), bname, &device, cores, &cfg, &settings)?;
        report.results.extend(results);
    }
    report.compute_ratios();
    if args.json {
        outln!(
            "{}",
            serde_json::to_string(&report).map_err(|e| Failure {
                code: 1,
                message: format!("serialising the report: {e}"),
            })?
        )?;
    } else {
        out!("{}", report.table())?;
    }
    Ok(())
}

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
    let suspension = match (&args.problem, &args.topology) {
        _ if args.networks.is_some() => true,
        (Some(_), Some(_)) => return Err(Failure::input("give either --problem or --topology, not both")),
        (None, None) => return Err(Failure::input("give --problem (zdt1, zdt2, zdt3, dtlz2, bnh, tnk, osy) or --topology (the suspension problem)")),
        (None, Some(_)) => true,
        (Some(_), None) => false,
    };
    let settings = Settings {
        pop_size: args.pop.unwrap_or(if suspension { 200 } else { 100 }),
        generations: args.gens.unwrap_or(if suspension { 100 } else { 250 }),
        seed: args.seed,
        sbx_eta: args.sbx_eta,
        sbx_prob: args.sbx_prob,
        pm_eta: args.pm_eta,
        pm_prob_var: args.pm_prob_var,
        ..Settings::default()
    };
    settings.validate()?;
    if args.networks.is_some() {
        return super::networks::search(args, settings);
    }
    let start = std::time::Instant::now();
    if !suspension && args.run.monte_carlo_given() {
        return Err(Failure::input(
            "--roads and --perturb apply to the suspension problem (--topology), not to --problem",
        ));
    }
    let vehicle = args.run.vehicle_flags_given();
    if !suspension && !vehicle.is_empty() {
        return Err(Failure::input(format!(
            "{} set the vehicle's run and apply to the suspension problem (--topology), not to --problem",
            vehicle.join(", ")
        )));
    }
    let (state, lines) = match &args.problem {
        Some(name) => (optimize_benchmark(name, &args, settings)?, Vec::new()),
        None => optimize_suspension(&args, settings)?,
    };
    let last = state.history.last();
    outln!(
        "isdlab optimize: {} pop {} gens {} seed {}: {} evaluations, {} feasible, hypervolume {}, {:.2} s; wrote {}",
        state.problem,
        state.settings.pop_size,
        state.generation,
        state.settings.seed,
        state.evaluations,
        last.map(|h| h.feasible).unwrap_or(0),
        last.and_then(|h| h.hypervolume).map(|v| format!("{v:.6e}")).unwrap_or_else(|| "-".into()),
        start.elapsed().as_secs_f64(),
        args.out.display()
    )?;
    for line in lines {
        outln!("{line}")?;
    }
    Ok(())
}

pub fn crosscheck(args: CrosscheckArgs) -> Result<(), Failure> {
    if args.lanes < 2 || args.lanes > 10_000_000 {
        return Err(Failure::input(format!(
            "--lanes {} is out of range: allowed 2 to 10000000",
            args.lanes
        )));
    }
    let overrides = Overrides {
        road_class: args.road_class.map(|c| c.name().to_string()),
        ..Overrides::default()
    };
    let cfg = Config::load(args.config.as_deref(), &overrides)?;
    cfg.validate()?;
    use isdlab::studies::crosscheck::{CrosscheckOptions, ENSEMBLE, ENSEMBLE_MAX, SPREAD_FACTOR};
    if !(ENSEMBLE..=ENSEMBLE_MAX).contains(&args.ensemble) {
        return Err(Failure::input(format!(
            "--ensemble {} is out of range: allowed {ENSEMBLE} to {ENSEMBLE_MAX}",
            args.ensemble
        )));
    }
    let mut gpu = GpuBackend::new().map_err(|e| Failure {
        code: 1,
        message: format!("crosscheck needs a GPU adapter: {e}"),
    })?;
    gpu.set_progress(gpu_progress("crosscheck gpu"));
    let mut cpu = isdlab::engine::CpuBackend::new();
    cpu.set_progress(cpu_progress("crosscheck cpu"));
    let adapter = gpu.adapter().clone();
    let opts = CrosscheckOptions {
        lanes: args.lanes,
        seed: args.seed,
        ensemble: args.ensemble,
        probes: !args.no_probes,
    };
    let report =
        isdlab::studies::crosscheck::run_crosscheck_with(&mut cpu, &mut gpu, adapter, &cfg, opts)?;
    if args.json {
        outln!("{}", report.to_json())?;
    } else {
        out!("{}", report.table())?;
    }
    let v = &report.verdict;
    if v.pass {
        Ok(())
    } else {
        Err(Failure {
            code: 1,
            message: format!(
                "crosscheck failed: {} metric value(s) beyond max(tolerance, {SPREAD_FACTOR} × spread), {} divergence mismatch(es), {} lane(s) whose roundoff ensemble disagrees on divergence; max relative difference {:.3e}",
                v.metrics.iter().map(|(_, d)| d.failed_lanes).sum::<usize>(),
                v.divergence_mismatches,
                v.ensemble_divergences,
                v.max_rel
            ),
        })
    }
}

/// `isdlab config`: every default as TOML, headed by the built-in names;
/// `--list` the built-in configurations; `--show NAME` one of them.
pub fn config(args: ConfigArgs) -> Result<(), Failure> {
    use isdlab::config::{builtin_config, builtin_names, BUILTIN_CONFIGS};
    let defaults = || {
        toml::to_string_pretty(&Config::default()).map_err(|e| Failure {
            code: 1,
            message: format!("serialising the default config: {e}"),
        })
    };
    let text = if args.list {
        let width = BUILTIN_CONFIGS
            .iter()
            .map(|b| b.name.len())
            .max()
            .unwrap_or(7)
            .max(7);
        let mut t = format!(
            "{:<width$}  the built-in defaults (isdlab config)\n",
            "default"
        );
        for b in &BUILTIN_CONFIGS {
            t.push_str(&format!("{:<width$}  {}\n", b.name, b.about));
        }
        t
    } else if let Some(name) = &args.show {
        match name.as_str() {
            "default" => defaults()?,
            _ => builtin_config(name)
                .ok_or_else(|| {
                    Failure::input(format!(
                        "--show: no built-in configuration '{}'; allowed: default, {}",
                        isdlab::validate::excerpt(name, 80),
                        builtin_names()
                    ))
                })?
                .toml
                .to_string(),
        }
    } else {
        format!(
            "# isdlab {}: every default. Built-in configurations (--config NAME from any directory; \
             isdlab config --show NAME prints one): {}\n{}",
            env!("CARGO_PKG_VERSION"),
            builtin_names(),
            defaults()?
        )
    };
    out!("{text}")?;
    Ok(())
}

/// `optimize --problem NAME`: a benchmark problem.
fn optimize_benchmark(
    name: &str,
    args: &OptimizeArgs,
    settings: isdlab::opt::nsga2::Settings,
) -> Result<isdlab::opt::nsga2::RunState, Failure> {
    use isdlab::opt::problems::Benchmark;
    use isdlab::opt::run::{run_optimization, RunRequest};
    use isdlab::report::optimize::write_results;
    let mut problem = Benchmark::from_name(name)?;
    let mut req = RunRequest {
        settings,
        reference_point: problem.reference_point(),
        out: args.out.clone(),
        resume: args.resume,
        context: json!({"kind": "benchmark"}),
        progress: generation_bar(args.quiet),
        stop: Some(interrupt_flag()),
    };
    let _lock = take_out(&args.out, resume_from(&args.out, args.resume).as_deref())?;
    let outcome = run_optimization(&mut problem, &mut req)?;
    write_results(&problem, &outcome, &req, None)?;
    Ok(outcome.state)
}

/// `optimize --topology EXPR`: the suspension problem of one network.
fn optimize_suspension(
    args: &OptimizeArgs,
    settings: isdlab::opt::nsga2::Settings,
) -> Result<(isdlab::opt::nsga2::RunState, Vec<String>), Failure> {
    use isdlab::opt::run::{run_optimization, RunRequest};
    use isdlab::report::optimize::write_results;
    let (cfg, mc) = args.run.setup(None)?;
    let road_seed = cfg.road.seed;
    let topo_name = args.topology.clone().unwrap_or_default();
    let topology =
        Arc::new(resolve(&topo_name).map_err(|e| Failure::input(format!("--topology: {e}")))?);
    let pop = args.pop.unwrap_or(200);
    let mut opened = open(args.run.backend(), None, pop)?;
    let backend_name = backend_context(&opened);
    let on_gpu = opened.adapter().is_some();
    let mut problem = isdlab::studies::optimize::SuspensionProblem::new(
        cfg.clone(),
        topology.clone(),
        road_seed,
        opened.evaluator(),
    )?
    .with_monte_carlo(mc.clone())?;
    let _lock = take_out(&args.out, resume_from(&args.out, args.resume).as_deref())?;
    let mut req = RunRequest {
        settings,
        reference_point: problem.reference_point(),
        out: args.out.clone(),
        resume: args.resume,
        context: problem.run_context(&backend_name),
        progress: generation_bar(args.quiet),
        stop: Some(interrupt_flag()),
    };
    let mut outcome = run_optimization(&mut problem, &mut req)?;
    let confirmation = if on_gpu && !args.no_confirm {
        let started = std::time::Instant::now();
        let mut cpu = open(BackendName::Cpu, None, pop)?;
        let c = isdlab::studies::confirm::confirm_state(&problem, &outcome.state, cpu.evaluator())?;
        let wall = started.elapsed().as_secs_f64();
        outcome.wall_time_s += wall;
        Some((c, wall))
    } else {
        None
    };
    let report = isdlab::report::optimize::SuspensionReport {
        model: &problem,
        confirmation: confirmation.as_ref().map(|(c, _)| c),
    };
    write_results(&problem, &outcome, &req, Some(report))?;
    let mut lines = isdlab::report::optimize::front_summary(
        &outcome.state,
        &problem,
        confirmation.as_ref().map(|(c, _)| c),
    );
    if let Some((_, wall)) = &confirmation {
        if let Some(last) = lines.last_mut() {
            last.push_str(&format!(" ({wall:.2} s)"));
        }
    }
    Ok((outcome.state, lines))
}

/// The checkpoint an optimisation's `--resume` continues from.
fn resume_from(out: &std::path::Path, resume: bool) -> Option<std::path::PathBuf> {
    resume.then(|| isdlab::opt::run::resume_checkpoint(out))
}
