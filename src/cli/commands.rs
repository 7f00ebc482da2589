//! The commands: each turns its arguments into library calls and prints.

use super::out::{out, outln, print_result};
use isdlab::engine::BatchEvaluator as _;

use super::args::*;
use super::backend::*;
use super::failure::*;
use super::run::assignments;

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
            config: args.run.load_config(args.params.as_deref(), None)?,
            base: args.run.load_config(None, None)?,
            params_given: args.params.is_some(),
            config_file: args
                .run
                .config
                .as_ref()
                .map(|p| isdlab::config::ConfigSource::of(p).describe()),
        },
    };
    let compare_params = assignments(args.compare_params.as_deref(), "--compare-params")?;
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
    let out = isdlab::app::take_fresh(args.out.as_deref())?;
    let result = simulate_to(&args, sim);
    if result.is_err() {
        out.abandon();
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
        isdlab::report::simulate::write_simulation(&out, dir)
            .map_err(|e| Failure::failed(format!("writing {e}")))?;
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
    let params = assignments(args.params.as_deref(), "--params")?;
    let info = isdlab::app::inspect::topology(&args.name, &params)?;
    print_result(args.json, info.to_json(), info.text())
}

pub fn bench(args: BenchArgs) -> Result<(), Failure> {
    use isdlab::app::bench::{prepare, BenchRequest, MAX_BENCH_LANES};
    let sizes = isdlab::validate::parse_counts(&args.lanes, "--lanes", 1, MAX_BENCH_LANES)
        .map_err(Failure::input)?;
    let mut bench = prepare(&BenchRequest {
        sizes,
        threads: args.threads,
        maneuver: args.maneuver.kind(),
        duration: args.duration,
        dt: args.dt,
        networks: args.networks.clone(),
        repeat: args.repeat,
        seed: args.seed,
    })?;
    for &name in &args.backend {
        let mut backend = open(name, args.threads, bench.largest())?;
        let label = format!("bench {}", backend.backend_name());
        show_progress(&mut backend, &label);
        bench.measure(&mut backend)?;
    }
    let report = bench.finish();
    let json = serde_json::to_string(&report)
        .map_err(|e| Failure::failed(format!("serialising the report: {e}")))?;
    print_result(args.json, json, report.table())
}

pub fn crosscheck(args: CrosscheckArgs) -> Result<(), Failure> {
    use isdlab::app::crosscheck::{failure_message, run, CrosscheckRequest};
    let report = run(CrosscheckRequest {
        config: args.config.clone(),
        road_class: args.road_class.map(|c| c.class()),
        lanes: args.lanes,
        seed: args.seed,
        ensemble: args.ensemble,
        probes: !args.no_probes,
        gpu_progress: gpu_progress("crosscheck gpu"),
        cpu_progress: cpu_progress("crosscheck cpu"),
    })?;
    print_result(args.json, report.to_json(), report.table())?;
    match failure_message(&report.verdict) {
        None => Ok(()),
        Some(message) => Err(Failure::failed(message)),
    }
}

/// `isdlab config`: every default as TOML, headed by the built-in names;
/// `--list` the built-in configurations; `--show NAME` one of them.
pub fn config(args: ConfigArgs) -> Result<(), Failure> {
    use isdlab::app::inspect::{config_text, ConfigQuery};
    let query = match (&args.show, args.list) {
        (_, true) => ConfigQuery::List,
        (Some(name), false) => ConfigQuery::Show(name.clone()),
        (None, false) => ConfigQuery::Defaults,
    };
    out!("{}", config_text(&query)?)?;
    Ok(())
}
