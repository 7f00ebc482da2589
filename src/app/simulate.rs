//! `isdlab simulate`: one vehicle run (or a Monte Carlo set of them) of a
//! configuration or a design file, optionally beside another topology at
//! the configuration's own values, checked against the design's row when
//! it re-runs one.
//!
//! In two steps: [`prepare`] resolves the inputs (every bad input is
//! found here, before anything is computed), then [`Simulation::run`]
//! runs them on a backend the caller opened (of
//! [`Simulation::backend`], for about [`Simulation::lanes`] lanes).

use std::path::PathBuf;
use std::sync::Arc;

use super::AppError;
use crate::config::{Config, Overrides};
use crate::engine::metrics::Metrics;
use crate::engine::open::{Backend, BackendKind};
use crate::model::network::{resolve, Topology};
use crate::model::suspension::SuspensionParam;
use crate::studies::design::{check_rerun, Conditions, Design};
use crate::studies::montecarlo::{MonteCarlo, MonteCarloFlags};
use crate::studies::simulate::{
    run_monte_carlo, run_simulation, run_simulation_gpu, simulation_design_id, SimulationOutput,
    SimulationRequest,
};

/// Where a simulation's vehicle and suspension come from.
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)] // one value a request
pub enum Source {
    /// A design file (`isdlab design --out`): its network, values and the
    /// configuration it was found under, re-run.
    Design(PathBuf),
    /// A design already read ([`Design::load`], or picked from a result
    /// directory by [`crate::report::design::ResultDir`]), re-run as
    /// [`Source::Design`] re-runs a file; `name` stands for the file in
    /// the check and the outputs.
    Loaded { design: Box<Design>, name: String },
    /// A configuration.
    Config {
        /// The run's configuration (with `--params`), not yet validated.
        config: Config,
        /// The configuration's own values (without `--params`): what
        /// `compare` runs at, the passive reference of every study.
        base: Config,
        /// Whether `config` has values of its own (`--params`).
        params_given: bool,
        /// The configuration file, as the outputs describe it.
        config_file: Option<String>,
    },
}

/// What to simulate.
#[derive(Clone, Debug)]
pub struct SimulateRequest {
    pub source: Source,
    /// The run flags' overrides, applied to a design's configuration (a
    /// [`Source::Config`] carries them already).
    pub overrides: Overrides,
    /// The topology (a preset or a network expression) of a
    /// configuration's run; the configuration's own, else passive, where
    /// None.
    pub topology: Option<String>,
    /// Also simulate this topology at the configuration's own values.
    pub compare: Option<String>,
    /// Values on top of the configuration's for `compare`.
    pub compare_params: Vec<(String, f64)>,
    /// The Monte Carlo set; a design's own where none is given.
    pub monte_carlo: MonteCarloFlags,
    /// The backend: a design's own (the GPU where its row came from the
    /// GPU, else the cpu backend) where None.
    pub backend: Option<BackendKind>,
    /// Record a time series every this many steps (≥ 1).
    pub record_every: Option<usize>,
}

/// A simulation resolved and checked, ready to run.
pub struct Simulation {
    req: SimulationRequest,
    /// The design re-run, and the name of its file (or what stands for it).
    design: Option<(Design, String)>,
    /// The conditions of the run (before `compare_params`).
    conditions: Config,
    compare: Option<(Arc<Topology>, Config, &'static str)>,
    mc: MonteCarlo,
    on_top: Vec<(&'static SuspensionParam, f64)>,
    values_from: String,
    config_file: Option<String>,
    backend: BackendKind,
}

/// Resolves and checks a simulation's inputs.
pub fn prepare(r: SimulateRequest) -> Result<Simulation, AppError> {
    if r.record_every == Some(0) {
        return Err(AppError::Input(
            "--every 0 is out of range: allowed ≥ 1".into(),
        ));
    }
    let design = match &r.source {
        Source::Design(path) => Some((Design::load(path)?, path.display().to_string())),
        Source::Loaded { design, name } => Some(((**design).clone(), name.clone())),
        Source::Config { .. } => None,
    };
    let (mut cfg, mut base, values_from, config_file) = match (&r.source, &design) {
        (_, Some((d, name))) => {
            let (mut c, mut b) = (d.config(), d.conditions.config.clone());
            r.overrides.apply(&mut c)?;
            r.overrides.apply(&mut b)?;
            let file = match &r.source {
                Source::Design(_) => format!("{name} (a design file)"),
                _ => name.clone(),
            };
            (c, b, "the design's values".to_string(), Some(file))
        }
        (
            Source::Config {
                config,
                base,
                params_given,
                config_file,
            },
            None,
        ) => (
            config.clone(),
            base.clone(),
            if *params_given {
                "--params on the configuration's values".to_string()
            } else {
                "the configuration's values".to_string()
            },
            config_file.clone(),
        ),
        (Source::Design(_) | Source::Loaded { .. }, None) => {
            unreachable!("a design source is loaded")
        }
    };
    let seed = cfg.road.seed;
    let topology = match &design {
        Some((d, _)) => d.topology()?,
        None => {
            let name = r
                .topology
                .clone()
                .or_else(|| cfg.topology.clone())
                .unwrap_or_else(|| "passive".into());
            let t = resolve(&name).map_err(|e| AppError::Input(format!("--topology: {e}")))?;
            cfg.topology = Some(name);
            t
        }
    };
    cfg.validate()?;
    let compare = match &r.compare {
        Some(c) => Some(Arc::new(
            resolve(c).map_err(|e| AppError::Input(format!("--compare: {e}")))?,
        )),
        None => None,
    };
    let conditions = base.clone();
    let compare_from = if r.compare_params.is_empty() {
        "the configuration's values"
    } else {
        for (name, value) in &r.compare_params {
            base.suspension
                .set(name, *value)
                .map_err(|e| AppError::Input(format!("--compare-params: {e}")))?;
        }
        "--compare-params on the configuration's values"
    };
    base.validate()?;
    let mc = match &design {
        Some((d, _)) if !r.monte_carlo.given() => {
            let mut mc = d.conditions.mc.clone();
            mc.road_seed_base = seed;
            mc.validate()?;
            mc
        }
        _ => r.monte_carlo.at(seed)?,
    };
    // A design's values sit on top of each realisation's, as its row's did.
    let on_top = design
        .as_ref()
        .map(|(d, _)| d.set_values())
        .unwrap_or_default();
    let backend = match (&design, r.backend) {
        (_, Some(b)) => b,
        (Some((d, _)), None) if d.backend == "gpu" => BackendKind::Gpu,
        _ => BackendKind::Cpu,
    };
    let compare = compare.map(|c| {
        let mut other = base.clone();
        other.topology = Some(c.name.clone());
        (c, other, compare_from)
    });
    Ok(Simulation {
        req: SimulationRequest {
            config: cfg,
            topology: Arc::new(topology),
            road_seed: seed,
            record_every: r.record_every,
        },
        design,
        conditions,
        compare,
        mc,
        on_top,
        values_from,
        config_file,
        backend,
    })
}

impl Simulation {
    /// The backend to open.
    pub fn backend(&self) -> BackendKind {
        self.backend
    }

    /// About how many lanes a batch holds (the realisations).
    pub fn lanes(&self) -> usize {
        if self.mc.is_statistical() {
            self.mc.roads
        } else {
            1
        }
    }

    /// The backend the re-run design's row came from, if this re-runs one.
    pub fn design_backend(&self) -> Option<&str> {
        self.design.as_ref().map(|(d, _)| d.backend.as_str())
    }

    /// Runs the simulation (and `compare`) on `backend`.
    pub fn run(self, backend: &mut Backend) -> Result<SimulationOutput, AppError> {
        let mut out = self.run_one(self.req.clone(), &self.on_top, backend)?;
        out.config_file = self.config_file.clone();
        out.values_from = self.values_from.clone();
        let on_top_params: Vec<_> = self.on_top.iter().map(|(p, _)| *p).collect();
        out.design_id = simulation_design_id(
            &out.request.config,
            &out.request.topology,
            &self.mc,
            &on_top_params,
        );
        if let Some((d, name)) = &self.design {
            let rerun = match &out.monte_carlo {
                Some(m) => Metrics::from_array(std::array::from_fn(|k| m.summaries[k].mean)),
                None => out.result.metrics,
            };
            out.rerun = Some(check_rerun(
                d,
                name,
                &rerun,
                &Conditions::new(&self.conditions, &self.mc),
                out.backend,
            ));
        }
        if let Some((topology, config, from)) = &self.compare {
            let other = SimulationRequest {
                config: config.clone(),
                topology: topology.clone(),
                ..self.req.clone()
            };
            let mut o = self.run_one(other, &[], backend)?;
            o.values_from = from.to_string();
            o.design_id =
                simulation_design_id(&o.request.config, &o.request.topology, &self.mc, &[]);
            out.compare = Some(Box::new(o));
        }
        Ok(out)
    }

    fn run_one(
        &self,
        req: SimulationRequest,
        on_top: &[(&'static SuspensionParam, f64)],
        backend: &mut Backend,
    ) -> Result<SimulationOutput, AppError> {
        let mut out = match backend {
            Backend::Cpu(_) => run_simulation(req)?,
            Backend::Gpu(g) => run_simulation_gpu(req, g)?,
        };
        if self.mc.is_statistical() {
            let started = std::time::Instant::now();
            out.monte_carlo = Some(run_monte_carlo(
                &out.request.config,
                out.request.topology.clone(),
                &self.mc,
                on_top,
                backend.evaluator(),
            )?);
            out.wall_time_s += started.elapsed().as_secs_f64();
        }
        Ok(out)
    }
}
