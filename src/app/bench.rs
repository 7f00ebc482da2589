//! `isdlab bench`: lane throughput of one or more backends on the same
//! random lanes, side by side in one sitting (`crate::studies::bench`).

use crate::engine::BatchEvaluator as _;
use std::sync::Arc;

use super::AppError;
use crate::config::{Config, Overrides};
use crate::engine::open::Backend;
use crate::model::maneuver::ManeuverKind;
use crate::studies::bench::{bench_backend, BenchReport, BenchSettings, Machine};

/// The largest batch `isdlab bench` measures.
pub const MAX_BENCH_LANES: usize = 10_000_000;

/// What to measure.
#[derive(Clone, Debug)]
pub struct BenchRequest {
    /// The batch sizes, lanes (`--lanes`), each 1 to [`MAX_BENCH_LANES`].
    pub sizes: Vec<usize>,
    /// The CPU path's threads (`--threads`), 1 to 4 × the cores.
    pub threads: Option<usize>,
    pub maneuver: ManeuverKind,
    pub duration: Option<f64>,
    pub dt: Option<f64>,
    /// The networks the lanes take in turn (`--networks`, a budget or a
    /// list); None: passive and L1–L8.
    pub networks: Option<String>,
    /// Repetitions per size (1 to 1000); the median is reported.
    pub repeat: usize,
    pub seed: u64,
}

/// A bench in progress: its configuration, settings and the report the
/// backends' results join.
pub struct Bench {
    pub config: Config,
    pub settings: BenchSettings,
    pub report: BenchReport,
}

/// Checks `request` and builds its configuration and lanes' networks.
pub fn prepare(request: &BenchRequest) -> Result<Bench, AppError> {
    crate::validate::check_counts(&request.sizes, "--lanes", 1, MAX_BENCH_LANES)
        .map_err(AppError::Input)?;
    if request.sizes.is_empty() {
        return Err(AppError::Input(
            "--lanes: give at least one batch size".into(),
        ));
    }
    super::check_threads(request.threads)?;
    if request.repeat == 0 || request.repeat > 1000 {
        return Err(AppError::Input(format!(
            "--repeat {} is out of range: allowed 1 to 1000",
            request.repeat
        )));
    }
    let overrides = Overrides {
        maneuver: Some(request.maneuver),
        duration: request.duration,
        dt: request.dt,
        ..Overrides::default()
    };
    let config = Config::load(None, &overrides)?;
    config.validate()?;
    let topologies: Vec<_> = match &request.networks {
        Some(text) => super::search::search_networks(text, true)?
            .into_iter()
            .map(|(t, _)| Arc::new(t))
            .collect(),
        None => Vec::new(),
    };
    let network_count = if topologies.is_empty() {
        crate::model::network::PRESET_NAMES.len()
    } else {
        topologies.len()
    };
    let report = BenchReport {
        machine: Machine::probe(),
        maneuver: config.maneuver.kind.name().to_string(),
        duration_s: config.maneuver.duration(),
        dt: config.integrator.dt,
        repeat: request.repeat,
        seed: request.seed,
        networks: request.networks.clone().unwrap_or_else(|| "presets".into()),
        network_count,
        results: Vec::new(),
        ratio_gpu_cpu: Default::default(),
    };
    let settings = BenchSettings {
        sizes: request.sizes.clone(),
        repeat: request.repeat,
        seed: request.seed,
        topologies,
    };
    Ok(Bench {
        config,
        settings,
        report,
    })
}

impl Bench {
    /// The largest batch measured (the size to open a backend for).
    pub fn largest(&self) -> usize {
        self.settings.sizes.iter().copied().max().unwrap_or(1)
    }

    /// Measures `backend` at every size; its results join the report.
    pub fn measure(&mut self, backend: &mut Backend) -> Result<(), AppError> {
        if let Some(a) = backend.adapter() {
            self.report.machine.adapter = Some(a.clone());
        }
        let (name, device, cores) = (backend.backend_name(), backend.device(), backend.cores());
        let results = bench_backend(
            backend.evaluator(),
            name,
            &device,
            cores,
            &self.config,
            &self.settings,
        )?;
        self.report.results.extend(results);
        Ok(())
    }

    /// The report, with the gpu/cpu ratios of the sizes measured on both.
    pub fn finish(mut self) -> BenchReport {
        self.report.compute_ratios();
        self.report
    }
}
