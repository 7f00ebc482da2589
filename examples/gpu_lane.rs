use std::sync::Arc;
use isdlab::config::Config;
use isdlab::engine::gpu::GpuBackend;
use isdlab::engine::sampling::random_lanes;
use isdlab::engine::{BatchEvaluator, CpuBackend};
use isdlab::model::network::{preset, PRESET_NAMES};
fn main() {
    let idx: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let cfg = Config::default();
    let topologies: Vec<_> = PRESET_NAMES.iter().filter_map(|n| preset(n)).map(Arc::new).collect();
    let road_seeds: Vec<u64> = (1..=8).map(|s| s + 1000).collect();
    let batch = random_lanes(256, 31, &cfg.suspension, &topologies, &road_seeds);
    let lane = batch[idx].clone();
    println!("{} {:?} seed {}", lane.topology.name, lane.params, lane.road_seed);
    let c = CpuBackend::new().evaluate(&cfg, &[lane.clone()]).unwrap();
    let mut g = GpuBackend::new().unwrap();
    let gr = g.evaluate(&cfg, &[lane.clone()]).unwrap();
    for (k, (a, b)) in c[0].metrics.to_array().iter().zip(gr[0].metrics.to_array()).enumerate() {
        println!("{k}: cpu {a:.7e} gpu {b:.7e} rel {:.2e}", (b - a).abs() / a.abs());
    }
    let real = lane.topology.network.realise(&isdlab::engine::lane::axle_values(&lane.params, true)).unwrap();
    println!("front realisation: {:?}", real);
    let real = lane.topology.network.realise(&isdlab::engine::lane::axle_values(&lane.params, false)).unwrap();
    println!("rear realisation: {:?}", real);
}
