//! Opening a backend by name: `cpu`, `gpu` or `auto`.
//!
//! `auto` takes the fastest path on the machine, decided when it is opened:
//! * a real GPU (discrete, integrated or virtual) when one is present;
//! * else a software adapter (lavapipe) when, measured on a short
//!   calibration batch, it runs at least 1.1× the CPU reference path;
//! * else the CPU path.
//!
//! For batches of fewer than `MIN_SOFTWARE_GPU_LANES` lanes (a single
//! `simulate`) a software adapter is not calibrated for: the CPU path runs
//! them. The choice is said on the announcement callback (the CLI prints it
//! on stderr).

use std::sync::Arc;
use std::time::Instant;

use crate::config::Config;
use crate::engine::batch::{BatchEvaluator, LaneResult};
use crate::engine::cpu::{CpuBackend, LaneProgress};
use crate::engine::error::EngineError;
use crate::engine::gpu::{AdapterSummary, GpuBackend, Progress};
use crate::engine::lane::Lane;
use crate::engine::sampling::random_lanes;

/// Called with one line of text when `auto` has chosen.
pub type Announce = Box<dyn FnMut(&str) + Send>;

/// Which backend to open.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum BackendKind {
    /// The f64 reference on the CPU cores.
    #[default]
    Cpu,
    /// WGSL compute shaders in f32 on the best adapter.
    Gpu,
    /// The fastest here: a real GPU when present, else the cpu backend (or
    /// the software adapter where it measures faster).
    Auto,
}

impl BackendKind {
    /// `cpu`, `gpu` or `auto`.
    pub fn name(self) -> &'static str {
        match self {
            BackendKind::Cpu => "cpu",
            BackendKind::Gpu => "gpu",
            BackendKind::Auto => "auto",
        }
    }

    /// The backend of a name; the error names `--backend` and what is
    /// allowed.
    pub fn parse(text: &str) -> Result<BackendKind, EngineError> {
        match text {
            "cpu" => Ok(BackendKind::Cpu),
            "gpu" => Ok(BackendKind::Gpu),
            "auto" => Ok(BackendKind::Auto),
            other => Err(EngineError::Config(crate::config::ConfigError::Invalid {
                field: "--backend".into(),
                message: format!("'{other}' is not a backend; allowed: cpu, gpu, auto"),
            })),
        }
    }
}

/// A backend opened by name.
pub enum Backend {
    Cpu(CpuBackend),
    Gpu(Box<GpuBackend>),
}

impl std::fmt::Debug for Backend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Backend::Cpu(c) => c.fmt(f),
            Backend::Gpu(g) => g.fmt(f),
        }
    }
}

/// Smaller batches run on the CPU path under `auto` when the only adapter
/// is a software one (no calibration is worth it for them).
pub(crate) const MIN_SOFTWARE_GPU_LANES: usize = 16;
/// Lanes and steps of `auto`'s calibration batch.
const CALIBRATION_LANES: usize = 256;
const CALIBRATION_STEPS: usize = 250;

/// Opens `cpu`, `gpu` or `auto` for batches of about `batch_lanes` lanes;
/// `threads` limits the CPU path's worker threads. `auto` says what it
/// chose (and why) on `announce`. Errors: `gpu` without an adapter is
/// [`EngineError::Gpu`].
pub fn open_backend(
    kind: BackendKind,
    threads: Option<usize>,
    announce: Option<Announce>,
    batch_lanes: usize,
) -> Result<Backend, EngineError> {
    let cpu = || -> Result<CpuBackend, EngineError> {
        match threads {
            Some(t) => CpuBackend::with_threads(t),
            None => Ok(CpuBackend::new()),
        }
    };
    let mut announce = announce;
    let mut say = |line: String| {
        if let Some(a) = announce.as_mut() {
            a(&line);
        }
    };
    match kind {
        BackendKind::Cpu => Ok(Backend::Cpu(cpu()?)),
        BackendKind::Gpu => Ok(Backend::Gpu(Box::new(GpuBackend::new()?))),
        BackendKind::Auto => match GpuBackend::new() {
            Ok(g) if !g.adapter().is_cpu() => {
                let a = g.adapter();
                say(format!(
                    "backend auto: using GPU adapter {} ({}, {})",
                    a.name, a.driver, a.backend
                ));
                Ok(Backend::Gpu(Box::new(g)))
            }
            Ok(g) if batch_lanes < MIN_SOFTWARE_GPU_LANES => {
                say(format!(
                    "backend auto: no GPU (only the software adapter {}); a batch of {batch_lanes} lane(s) runs on the cpu backend",
                    g.adapter().name
                ));
                Ok(Backend::Cpu(cpu()?))
            }
            Ok(mut g) => {
                let mut c = cpu()?;
                let name = g.adapter().name.clone();
                match calibrate(&mut c, &mut g) {
                    Ok(speedup) if speedup >= 1.1 => {
                        say(format!(
                            "backend auto: no GPU; the software adapter {name} runs {speedup:.1}x the cpu backend here (calibrated on {CALIBRATION_LANES} lanes); using it"
                        ));
                        Ok(Backend::Gpu(Box::new(g)))
                    }
                    Ok(speedup) => {
                        say(format!(
                            "backend auto: no GPU; the software adapter {name} runs {speedup:.2}x the cpu backend here; using the cpu backend"
                        ));
                        Ok(Backend::Cpu(c))
                    }
                    Err(EngineError::Gpu(e)) => {
                        say(format!(
                            "backend auto: the software adapter {name} failed ({e}); using the cpu backend"
                        ));
                        Ok(Backend::Cpu(c))
                    }
                    Err(e) => Err(e),
                }
            }
            Err(e) => {
                say(format!("backend auto: {e}; using the cpu backend"));
                Ok(Backend::Cpu(cpu()?))
            }
        },
    }
}

/// How many times faster the adapter runs the same batch than the CPU path
/// (after a warm-up that compiles its pipeline), on the default vehicle and
/// manoeuvre: L4 (one pipeline to compile, the order of most presets) with
/// random parameters over the box, 250 steps.
fn calibrate(cpu: &mut CpuBackend, gpu: &mut GpuBackend) -> Result<f64, EngineError> {
    let mut cfg = Config::default();
    cfg.maneuver.duration_s = Some(CALIBRATION_STEPS as f64 * cfg.integrator.dt);
    let topologies = vec![Arc::new(
        crate::model::network::preset("L4").expect("preset L4 exists"),
    )];
    let lanes = random_lanes(
        CALIBRATION_LANES,
        7,
        &cfg.suspension,
        &topologies,
        &[cfg.road.seed],
    );
    gpu.evaluate(&cfg, &lanes[..64])?;
    let t = Instant::now();
    gpu.evaluate(&cfg, &lanes)?;
    let gpu_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    cpu.evaluate(&cfg, &lanes)?;
    let cpu_s = t.elapsed().as_secs_f64();
    Ok(cpu_s / gpu_s.max(1e-9))
}

/// A backend opened by name evaluates as the one it holds.
impl BatchEvaluator for Backend {
    /// "cpu" or "gpu".
    fn backend_name(&self) -> &'static str {
        match self {
            Backend::Cpu(_) => "cpu",
            Backend::Gpu(_) => "gpu",
        }
    }

    fn evaluate(&mut self, cfg: &Config, lanes: &[Lane]) -> Result<Vec<LaneResult>, EngineError> {
        self.evaluator().evaluate(cfg, lanes)
    }

    fn set_stop(&mut self, stop: Option<Arc<std::sync::atomic::AtomicBool>>) {
        self.evaluator().set_stop(stop)
    }
}

impl Backend {
    /// The evaluator behind the trait.
    pub(crate) fn evaluator(&mut self) -> &mut dyn BatchEvaluator {
        match self {
            Backend::Cpu(c) => c,
            Backend::Gpu(g) => g.as_mut(),
        }
    }

    /// Progress callbacks: per finished lane on the CPU path, per
    /// submission on a GPU.
    pub fn set_progress(
        &mut self,
        cpu: Option<LaneProgress>,
        gpu: Option<Box<dyn FnMut(Progress) + Send>>,
    ) {
        match self {
            Backend::Cpu(c) => c.set_progress(cpu),
            Backend::Gpu(g) => g.set_progress(gpu),
        }
    }

    /// The backend as a result's run.json records it: `{"backend":
    /// "cpu"}` or `{"backend": "gpu", "adapter": …}`.
    pub(crate) fn context(&self) -> serde_json::Value {
        match self.adapter() {
            None => serde_json::json!({"backend": "cpu"}),
            Some(a) => serde_json::json!({"backend": "gpu", "adapter": a}),
        }
    }

    /// The GPU adapter, on the gpu backend.
    pub(crate) fn adapter(&self) -> Option<&AdapterSummary> {
        match self {
            Backend::Cpu(_) => None,
            Backend::Gpu(g) => Some(g.adapter()),
        }
    }

    /// The device in words: "N threads" or the adapter's name.
    pub(crate) fn device(&self) -> String {
        match self {
            Backend::Cpu(c) => format!("{} threads", c.threads()),
            Backend::Gpu(g) => g.adapter().name.clone(),
        }
    }

    /// CPU cores doing the work: the CPU path's threads, a software
    /// adapter's threads; None for a hardware GPU.
    pub(crate) fn cores(&self) -> Option<usize> {
        match self {
            Backend::Cpu(c) => Some(c.threads()),
            Backend::Gpu(g) if g.adapter().is_cpu() => Some(software_adapter_threads()),
            Backend::Gpu(_) => None,
        }
    }
}

/// Logical CPUs available to this process.
pub(crate) fn available_cpus() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// Threads a software adapter (lavapipe) runs on: `LP_NUM_THREADS`, else
/// all cores.
pub(crate) fn software_adapter_threads() -> usize {
    std::env::var("LP_NUM_THREADS")
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok())
        .filter(|&n| n > 0)
        .unwrap_or_else(available_cpus)
}
