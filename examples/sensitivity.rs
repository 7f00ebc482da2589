use std::sync::Arc;
use isdlab::config::Config;
use isdlab::engine::sampling::random_lanes;
use isdlab::engine::{BatchEvaluator, CpuBackend};
use isdlab::model::network::{preset, PRESET_NAMES};
fn main() {
    let idx: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let eps: f64 = std::env::args().nth(2).unwrap().parse().unwrap();
    let cfg = Config::default();
    let topologies: Vec<_> = PRESET_NAMES.iter().filter_map(|n| preset(n)).map(Arc::new).collect();
    let road_seeds: Vec<u64> = (1..=8).map(|s| s + 1000).collect();
    let batch = random_lanes(256, 31, &cfg.suspension, &topologies, &road_seeds);
    let lane = batch[idx].clone();
    let c = CpuBackend::new().evaluate(&cfg, &[lane.clone()]).unwrap();
    let mut cfg2 = cfg.clone();
    cfg2.maneuver.speed *= 1.0 + eps;
    let d = CpuBackend::new().evaluate(&cfg2, &[lane.clone()]).unwrap();
    for (k, (a, b)) in c[0].metrics.to_array().iter().zip(d[0].metrics.to_array()).enumerate() {
        println!("{k}: base {a:.7e} perturbed {b:.7e} rel {:.2e}", (b - a).abs() / a.abs());
    }
}
