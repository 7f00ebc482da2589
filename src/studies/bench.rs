//! `isdlab bench`: lane throughput of one or more backends on the same
//! random lanes, side by side in one sitting. Speed is measured here and in
//! the criterion benches, never asserted in tests.
//!
//! Each backend first runs a warm-up batch (compiling GPU pipelines and
//! generating the roads), then every batch size `repeat` times, each time
//! with new parameter sets; the median
//! wall time is reported. Figures:
//! * lane-steps/s: lanes × steps per lane / wall s;
//! * lane-s/s: simulated lane-seconds per wall second (lanes × duration /
//!   wall s), fair across step sizes;
//! * per core: lane-s/s divided by the CPU cores doing the work (the CPU
//!   path's threads; a software adapter's threads, `LP_NUM_THREADS` or all
//!   cores); none for a hardware GPU.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

pub(crate) use crate::engine::open::available_cpus;

use crate::config::Config;
use crate::dsp::median;
use crate::engine::batch::{step_count, BatchEvaluator};
use crate::engine::error::EngineError;
use crate::engine::gpu::AdapterSummary;
use crate::engine::sampling::random_lanes;

/// The machine the numbers came from.
#[derive(Clone, Debug, Serialize)]
pub struct Machine {
    /// Logical CPUs available to this process.
    pub cpus: usize,
    pub cpu_model: String,
    /// The GPU adapter of the gpu runs (null without one).
    pub adapter: Option<AdapterSummary>,
}

impl Machine {
    pub(crate) fn probe() -> Machine {
        Machine {
            cpus: available_cpus(),
            cpu_model: cpu_model(),
            adapter: None,
        }
    }
}

/// The CPU's model name (Linux: /proc/cpuinfo), or "unknown".
pub(crate) fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

/// One backend at one batch size.
#[derive(Clone, Debug, Serialize)]
pub struct BenchResult {
    /// "cpu" or "gpu".
    pub backend: String,
    /// The device: "N threads" or the adapter's name.
    pub device: String,
    pub lanes: usize,
    /// Steps per lane.
    pub steps: usize,
    /// Median wall time of the repetitions, s.
    pub wall_s: f64,
    /// Every repetition's wall time, s.
    pub walls_s: Vec<f64>,
    pub lane_steps_per_s: f64,
    pub lane_seconds_per_s: f64,
    /// lane-s/s per CPU core doing the work; null for a hardware GPU.
    pub per_core: Option<f64>,
    /// Those cores; null for a hardware GPU.
    pub cores: Option<usize>,
    /// Lanes that diverged (random parameters over the box; 0 expected).
    pub diverged: usize,
}

/// A whole `isdlab bench` run.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    pub machine: Machine,
    pub maneuver: String,
    pub duration_s: f64,
    pub dt: f64,
    pub repeat: usize,
    pub seed: u64,
    /// The networks the lanes took in turn (`--networks`; "presets":
    /// passive and L1–L8) and how many.
    pub networks: String,
    pub network_count: usize,
    pub results: Vec<BenchResult>,
    /// gpu lane-s/s over cpu lane-s/s per batch size (both measured).
    pub ratio_gpu_cpu: BTreeMap<String, f64>,
}

/// What to measure.
#[derive(Clone, Debug)]
pub struct BenchSettings {
    pub sizes: Vec<usize>,
    pub repeat: usize,
    pub seed: u64,
    /// The networks the lanes take in turn (empty: passive and L1–L8).
    pub topologies: Vec<Arc<crate::model::network::Topology>>,
}

/// The lanes of one batch size: random parameters over the optimisation
/// box, the settings' networks (or every preset) in turn, 8 road seeds.
/// The same for every backend.
pub(crate) fn bench_lanes(
    cfg: &Config,
    n: usize,
    seed: u64,
    topologies: &[Arc<crate::model::network::Topology>],
) -> Vec<crate::engine::Lane> {
    let presets: Vec<_>;
    let topologies = if topologies.is_empty() {
        presets = crate::model::network::presets()
            .into_iter()
            .map(Arc::new)
            .collect();
        &presets[..]
    } else {
        topologies
    };
    let seeds: Vec<u64> = (1..=8).collect();
    random_lanes(n, seed, &cfg.suspension, topologies, &seeds)
}

/// Measures one backend: a warm-up batch, then every size `repeat` times.
/// `cores` is the number of CPU cores doing the work (None for a hardware
/// GPU).
pub(crate) fn bench_backend(
    backend: &mut dyn BatchEvaluator,
    backend_name: &str,
    device: &str,
    cores: Option<usize>,
    cfg: &Config,
    settings: &BenchSettings,
) -> Result<Vec<BenchResult>, EngineError> {
    let steps = step_count(cfg);
    let largest = settings.sizes.iter().copied().max().unwrap_or(1);
    // Every batch draws new parameter sets (seed + repetition), as each
    // NSGA-II generation does: a backend's cache of lane models never
    // serves a timed batch, while roads (8 seeds) are reused as they are in
    // real runs.
    let warmup = bench_lanes(
        cfg,
        largest.min(256),
        settings.seed.wrapping_sub(1),
        &settings.topologies,
    );
    backend.evaluate(cfg, &warmup)?;
    let mut out = Vec::new();
    for &n in &settings.sizes {
        let mut walls = Vec::with_capacity(settings.repeat);
        let mut diverged = 0;
        for rep in 0..settings.repeat.max(1) {
            // Seeded by size and repetition: no two timed batches share lanes.
            let seed = settings
                .seed
                .wrapping_add(rep as u64)
                .wrapping_add((n as u64) << 24);
            let lanes = bench_lanes(cfg, n, seed, &settings.topologies);
            let start = Instant::now();
            let results = backend.evaluate(cfg, &lanes)?;
            walls.push(start.elapsed().as_secs_f64());
            diverged = results.iter().filter(|r| r.diverged).count();
        }
        let wall = median(&walls);
        let lane_seconds_per_s = n as f64 * cfg.maneuver.duration() / wall;
        out.push(BenchResult {
            backend: backend_name.to_string(),
            device: device.to_string(),
            lanes: n,
            steps,
            wall_s: wall,
            walls_s: walls,
            lane_steps_per_s: n as f64 * steps as f64 / wall,
            lane_seconds_per_s,
            per_core: cores.map(|c| lane_seconds_per_s / c.max(1) as f64),
            cores,
            diverged,
        });
    }
    Ok(out)
}

impl BenchReport {
    /// Fills in the gpu/cpu ratio of every size measured on both.
    pub(crate) fn compute_ratios(&mut self) {
        self.ratio_gpu_cpu.clear();
        for g in self.results.iter().filter(|r| r.backend == "gpu") {
            if let Some(c) = self
                .results
                .iter()
                .find(|r| r.backend == "cpu" && r.lanes == g.lanes)
            {
                self.ratio_gpu_cpu.insert(
                    g.lanes.to_string(),
                    g.lane_seconds_per_s / c.lane_seconds_per_s,
                );
            }
        }
    }

    /// A readable table.
    pub fn table(&self) -> String {
        let mut s = format!(
            "isdlab bench: {}, {} s at dt {} s ({} steps per lane), median of {}, lanes over {} network(s) ({}); {} CPUs ({})\n",
            self.maneuver,
            self.duration_s,
            self.dt,
            self.results.first().map(|r| r.steps).unwrap_or(0),
            self.repeat,
            self.network_count,
            self.networks,
            self.machine.cpus,
            self.machine.cpu_model
        );
        s.push_str(&format!(
            "{:<8} {:<36} {:>8} {:>10} {:>12} {:>12} {:>14} {:>8}\n",
            "backend",
            "device",
            "lanes",
            "wall s",
            "lane-steps/s",
            "lane-s/s",
            "lane-s/s/core",
            "gpu/cpu"
        ));
        for r in &self.results {
            let ratio = if r.backend == "gpu" {
                self.ratio_gpu_cpu
                    .get(&r.lanes.to_string())
                    .map(|x| format!("{x:.2}"))
                    .unwrap_or_else(|| "-".into())
            } else {
                "-".into()
            };
            s.push_str(&format!(
                "{:<8} {:<36} {:>8} {:>10.3} {:>12.4e} {:>12.1} {:>14} {:>8}\n",
                r.backend,
                truncate(&r.device, 36),
                r.lanes,
                r.wall_s,
                r.lane_steps_per_s,
                r.lane_seconds_per_s,
                r.per_core
                    .map(|p| format!("{p:.1}"))
                    .unwrap_or_else(|| "-".into()),
                ratio
            ));
        }
        s
    }
}

fn truncate(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        s.chars().take(n - 1).chain(['…']).collect()
    }
}
