//! The commands: each turns its arguments into library calls and prints.

use super::out::{out, outln};
use std::sync::Arc;

use serde_json::json;

use isdlab::config::{Config, Overrides};
use isdlab::engine::gpu::GpuBackend;
use isdlab::model::network::{resolve, ElementValues};

use super::args::*;
use super::backend::*;
use super::failure::*;
use super::run::parse_assignments;

pub fn simulate(args: SimulateArgs) -> Result<(), Failure> {
    use isdlab::app::simulate::{prepare, SimulateRequest, Source};
    if args.every == 0 {
        return Err(Failure::input("--every 0 is out of range: allowed ≥ 1"));
    }
    let source = match &args.design {
        Some(_) if args.run.config.is_some() => {
            return Err(Failure::input(
                "--design carries the configuration it was found under; give either --design or --config",
            ));
        }
        Some(path) => Source::Design(path.clone()),
        None => Source::Config {
            config: args.run.load_config(args.params.as_deref())?,
            base: args.run.load_config(None)?,
            params_given: args.params.is_some(),
            config_file: args
                .run
                .config
                .as_ref()
                .map(|p| isdlab::config::ConfigSource::of(p).describe()),
        },
    };
    let compare_params = match &args.compare_params {
        Some(p) => parse_assignments(p, "--compare-params")?,
        None => Vec::new(),
    };
    let sim = prepare(SimulateRequest {
        source,
        overrides: args.run.overrides(None)?,
        topology: args.topology.clone(),
        compare: args.compare.clone(),
        compare_params,
        monte_carlo: args.run.monte_carlo_flags(),
        backend: args.run.backend.map(BackendName::kind),
        record_every: args.out.as_ref().map(|_| args.every),
    })?;
    // Taken before anything is computed: a second writer, or something
    // planted where a result file goes, is refused at once. A directory
    // the lock created is removed again when the run fails (a bad value
    // found only as it runs), so a failure writes nothing.
    let created = args.out.as_ref().filter(|d| !d.exists());
    let lock = match &args.out {
        Some(dir) => take_out(dir, None)?,
        None => None,
    };
    let result = simulate_to(&args, sim);
    if result.is_err() {
        drop(lock);
        if let Some(dir) = created {
            let _ = std::fs::remove_dir(dir);
        }
    }
    result
}

/// Runs a prepared simulation and writes and prints its results.
fn simulate_to(args: &SimulateArgs, sim: isdlab::app::simulate::Simulation) -> Result<(), Failure> {
    let name = BackendName::of(sim.backend());
    let mut backend = open(name, None, sim.lanes()).map_err(|f| match sim.design_backend() {
        Some(from) if args.run.backend.is_none() => Failure {
            message: format!(
                "{} (the design's row came from the {from} backend; --backend cpu re-runs it on the reference)",
                f.message
            ),
            ..f
        },
        _ => f,
    })?;
    let out = sim.run(&mut backend)?;
    if let Some(dir) = &args.out {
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
        maneuver: Some(args.maneuver.kind()),
        duration: args.duration,
        dt: args.dt,
        ..Overrides::default()
    };
    let cfg = Config::load(None, &overrides)?;
    cfg.validate()?;
    let topologies = match &args.networks {
        Some(text) => isdlab::app::search::search_networks(text, true)?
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

pub fn crosscheck(args: CrosscheckArgs) -> Result<(), Failure> {
    if args.lanes < 2 || args.lanes > 10_000_000 {
        return Err(Failure::input(format!(
            "--lanes {} is out of range: allowed 2 to 10000000",
            args.lanes
        )));
    }
    let overrides = Overrides {
        road_class: args.road_class.map(|c| c.class()),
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
