//! `isdlab crosscheck`: the GPU's f32 kernel against the f64 reference on
//! random lanes, every lane judged against its f32 roundoff ensemble
//! ([`crate::studies::crosscheck`]).

use std::path::PathBuf;

use super::AppError;
use crate::config::{Config, Overrides};
use crate::engine::cpu::LaneProgress;
use crate::engine::gpu::{GpuBackend, ProgressFn};
use crate::engine::CpuBackend;
use crate::model::road::RoadClass;
use crate::studies::crosscheck::{
    run_crosscheck_with, CrosscheckOptions, CrosscheckReport, Verdict, ENSEMBLE, ENSEMBLE_MAX,
    SPREAD_FACTOR,
};

/// The most lanes a crosscheck takes.
pub const MAX_CROSSCHECK_LANES: usize = 10_000_000;

/// What to cross-check.
pub struct CrosscheckRequest {
    /// A configuration file or built-in name (`--config`); None: the
    /// defaults.
    pub config: Option<PathBuf>,
    /// The road of every lane: a class, or Some(None) for a flat road.
    pub road_class: Option<Option<RoadClass>>,
    /// Random lanes, 2 to [`MAX_CROSSCHECK_LANES`], half per manoeuvre.
    pub lanes: usize,
    pub seed: u64,
    /// Members of the roundoff ensemble, 8 to 256 (`ENSEMBLE` to
    /// `ENSEMBLE_MAX` of `studies::crosscheck`).
    pub ensemble: usize,
    /// Also run the input probes (a diagnostic).
    pub probes: bool,
    /// Progress of the GPU's and the reference's batches.
    pub gpu_progress: Option<ProgressFn>,
    pub cpu_progress: Option<LaneProgress>,
}

/// Checks `request`, opens the GPU and the reference and judges every
/// lane. A failed verdict is still a report ([`failure_message`] says
/// why it failed).
pub fn run(request: CrosscheckRequest) -> Result<CrosscheckReport, AppError> {
    if !(2..=MAX_CROSSCHECK_LANES).contains(&request.lanes) {
        return Err(AppError::Input(format!(
            "--lanes {} is out of range: allowed 2 to {MAX_CROSSCHECK_LANES}",
            request.lanes
        )));
    }
    let overrides = Overrides {
        road_class: request.road_class,
        ..Overrides::default()
    };
    let config = Config::load(request.config.as_deref(), &overrides)?;
    config.validate()?;
    if !(ENSEMBLE..=ENSEMBLE_MAX).contains(&request.ensemble) {
        return Err(AppError::Input(format!(
            "--ensemble {} is out of range: allowed {ENSEMBLE} to {ENSEMBLE_MAX}",
            request.ensemble
        )));
    }
    let mut gpu = GpuBackend::new()
        .map_err(|e| AppError::Failed(format!("crosscheck needs a GPU adapter: {e}")))?;
    gpu.set_progress(request.gpu_progress);
    let mut cpu = CpuBackend::new();
    cpu.set_progress(request.cpu_progress);
    let adapter = gpu.adapter().clone();
    let opts = CrosscheckOptions {
        lanes: request.lanes,
        seed: request.seed,
        ensemble: request.ensemble,
        probes: request.probes,
    };
    Ok(run_crosscheck_with(
        &mut cpu, &mut gpu, adapter, &config, opts,
    )?)
}

/// Why `verdict` fails, in a line; None when it passes.
pub fn failure_message(verdict: &Verdict) -> Option<String> {
    if verdict.pass {
        return None;
    }
    Some(format!(
        "crosscheck failed: {} metric value(s) beyond max(tolerance, {SPREAD_FACTOR} × spread), {} divergence mismatch(es), {} lane(s) whose roundoff ensemble disagrees on divergence; max relative difference {:.3e}",
        verdict.metrics.iter().map(|(_, d)| d.failed_lanes).sum::<usize>(),
        verdict.divergence_mismatches,
        verdict.ensemble_divergences,
        verdict.max_rel
    ))
}
