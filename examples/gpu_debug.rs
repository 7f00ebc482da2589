use std::sync::Arc;
use isdlab::config::Config;
use isdlab::engine::gpu::GpuBackend;
use isdlab::engine::{BatchEvaluator, CpuBackend, Lane};
use isdlab::model::network::preset;
fn main() {
    let cfg = Config::default();
    let mut lanes = Vec::new();
    let which: Vec<(&str, u64)> = match std::env::args().nth(1).as_deref() { Some("1") => vec![("passive", 1)], Some("2") => vec![("passive", 1), ("passive", 1)], Some("3") => vec![("passive", 1), ("passive", 2)], Some("4") => vec![("passive", 1), ("L4", 1)], Some("5") => vec![("L4", 1)], Some("6") => vec![("L4", 1), ("L4", 1)], _ => vec![("passive", 1), ("passive", 2), ("L4", 1), ("L1", 1), ("L2", 1)] };
    for (t, seed) in which {
        lanes.push(Lane { topology: Arc::new(preset(t).unwrap()), params: cfg.suspension, road_seed: seed });
    }
    let c = CpuBackend::new().evaluate(&cfg, &lanes).unwrap();
    let mut g = GpuBackend::new().unwrap();
    let gr = g.evaluate(&cfg, &lanes).unwrap();
    for (i, (a, b)) in c.iter().zip(&gr).enumerate() {
        println!("{i} {} seed {}\n cpu {:?}\n gpu {:?}", lanes[i].topology.name, lanes[i].road_seed, a.metrics.to_array(), b.metrics.to_array());
    }
}
