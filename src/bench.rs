//! `isdlab bench`: lane throughput of a backend at several batch sizes.
//! Speed is measured here and in the criterion benches, never asserted in
//! tests.

use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

use crate::config::Config;
use crate::engine::batch::BatchEvaluator;
use crate::engine::error::EngineError;
use crate::engine::sampling::random_lanes;
use crate::model::network::presets;

/// One measured batch size.
#[derive(Clone, Debug, Serialize)]
pub struct BenchPoint {
    pub lanes: usize,
    pub wall_s: f64,
    pub lanes_per_s: f64,
    /// Integrated vehicle-seconds per wall second.
    pub realtime_factor: f64,
    pub diverged: usize,
}

/// Runs one batch of each size (random parameters over the box, every
/// preset topology, 8 road seeds) and times it.
pub fn run_bench(
    backend: &mut dyn BatchEvaluator,
    cfg: &Config,
    sizes: &[usize],
    seed: u64,
) -> Result<Vec<BenchPoint>, EngineError> {
    let topologies: Vec<_> = presets().into_iter().map(Arc::new).collect();
    let seeds: Vec<u64> = (1..=8).collect();
    let mut out = Vec::new();
    for &n in sizes {
        let lanes = random_lanes(n, seed, &cfg.suspension, &topologies, &seeds);
        let start = Instant::now();
        let results = backend.evaluate(cfg, &lanes)?;
        let wall = start.elapsed().as_secs_f64();
        out.push(BenchPoint {
            lanes: n,
            wall_s: wall,
            lanes_per_s: n as f64 / wall,
            realtime_factor: n as f64 * cfg.maneuver.duration() / wall,
            diverged: results.iter().filter(|r| r.diverged).count(),
        });
    }
    Ok(out)
}
