use std::sync::Arc;
use isdlab::config::Config;
use isdlab::engine::cpu::{make_road, simulate_lane, RunOptions};
use isdlab::engine::dynamics::ModelContext;
use isdlab::engine::gpu::GpuBackend;
use isdlab::engine::sampling::random_lanes;
use isdlab::model::network::{preset, PRESET_NAMES};
fn main() {
    let idx: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let cfg = Config::default();
    let topologies: Vec<_> = PRESET_NAMES.iter().filter_map(|n| preset(n)).map(Arc::new).collect();
    let road_seeds: Vec<u64> = (1..=8).map(|s| s + 1000).collect();
    let batch = random_lanes(256, 31, &cfg.suspension, &topologies, &road_seeds);
    let lane = batch[idx].clone();
    let ctx = ModelContext::new(&cfg);
    let road = make_road(&cfg, &ctx, lane.road_seed).unwrap();
    let (_, ts) = simulate_lane(&cfg, &ctx, &lane, &road, RunOptions { record_every: Some(1) }).unwrap();
    let ts = ts.unwrap();
    let mut g = GpuBackend::new().unwrap();
    let (_, tr) = g.evaluate_traced(&cfg, &[lane.clone()], &[0], 1).unwrap();
    let gts = GpuBackend::trace_to_timeseries(&cfg, &lane, &tr[&0], 1).unwrap();
    let names = ["u_mps", "distance_m", "heave_m", "pitch_rad", "roll_rad", "yaw_rate_radps", "omega_fl_radps", "omega_rl_radps", "z_u_fl_m", "net_fl_0", "tire_load_rr_N", "pitch_acc_radps2"];
    for k in [100usize, 500, 600, 700, 800, 1000, 1500, 2000, 3000, 4000] {
        let mut line = format!("t={:.1}", k as f64 * 0.001);
        for n in names {
            let a = ts.column(n).unwrap()[k];
            let b = gts.column(n).unwrap()[k];
            line += &format!(" {n}:{:.1e}", (a - b).abs());
        }
        println!("{line}");
    }
}
