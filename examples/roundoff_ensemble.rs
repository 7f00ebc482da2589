//! Is the GPU one more draw of the f32 roundoff ensemble? On the
//! crosscheck's lanes (defaults and configs/liu2023.toml, roads B, F and G),
//! runs the f64 reference, K + 1 members of its roundoff ensemble
//! ([`isdlab::engine::roundoff`]) and the GPU, and compares, over the
//! lane-metrics where roundoff decides (spread above 10⁻⁵, well above the
//! kernel's f32 function approximations), the GPU's deviation with the K
//! members' largest against a held-out member's. If the GPU's f32 run is
//! one more draw of what the ensemble samples, both exceed the K members'
//! largest deviation in about 1/(K + 1) of the cases and their ratio
//! quantiles agree. The kernel rounds in every operation a state passes
//! through before its first cancellation, the ensemble once per state and
//! stage: the ratio ρ of the medians measures the difference, and the
//! crosscheck's `SPREAD_FACTOR` allows for it.
//!
//! ```sh
//! cargo run --release --example roundoff_ensemble            # 512 lanes, K = 8
//! cargo run --release --example roundoff_ensemble -- 128 16  # 128 lanes, K = 16
//! cargo run --release --example roundoff_ensemble -- 256 8 F # road F only
//! ```

use isdlab::config::Config;
use isdlab::engine::gpu::GpuBackend;
use isdlab::engine::metrics::{METRIC_COUNT, METRIC_NAMES};
use isdlab::engine::roundoff::UNIT_ROUNDOFF;
use isdlab::engine::{BatchEvaluator, CpuBackend};
use isdlab::model::road::RoadClass;
use isdlab::studies::crosscheck::{crosscheck_batches, ensemble_spread, metric_diff};

/// Quantile `q` of sorted values.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let lanes: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(512);
    let k: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(8);
    let seed = 1u64;
    let roads: Vec<RoadClass> = match args.get(3) {
        Some(list) => list
            .chars()
            .map(|c| match c {
                'A' => RoadClass::A,
                'B' => RoadClass::B,
                'C' => RoadClass::C,
                'D' => RoadClass::D,
                'E' => RoadClass::E,
                'F' => RoadClass::F,
                'G' => RoadClass::G,
                'H' => RoadClass::H,
                _ => panic!("road classes are A to H, e.g. BFG"),
            })
            .collect(),
        None => vec![RoadClass::B, RoadClass::F, RoadClass::G],
    };
    let liu = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/liu2023.toml");
    let configs = [
        ("defaults", Config::default()),
        (
            "liu2023",
            Config::load(Some(&liu), &Default::default()).expect("configs/liu2023.toml"),
        ),
    ];
    let mut cpu = CpuBackend::new();
    let mut gpu = GpuBackend::new().expect("a GPU adapter (lavapipe: mesa-vulkan-drivers)");
    println!(
        "{lanes} lanes (seed {seed}), K = {k} members, δ uniform in ±{UNIT_ROUNDOFF:.3e}; \
         lane-metrics with spread > 1e-5 (relative), both sides not diverged\n"
    );
    println!(
        "| config | road | lane-metrics | GPU > spread | held-out > spread | GPU/spread q50 q90 q99 max | held-out/spread q50 q90 q99 max | ρ |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for (label, base) in &configs {
        for road in roads.iter().copied() {
            let mut base = base.clone();
            base.road.class = Some(road);
            let u0 = base.maneuver.speed;
            let (mut gpu_ratio, mut held_ratio) = (Vec::new(), Vec::new());
            for (m, (cfg, batch)) in crosscheck_batches(&base, lanes, seed)
                .into_iter()
                .enumerate()
            {
                let reference = cpu.evaluate(&cfg, &batch).expect("reference");
                let mut members = cpu
                    .evaluate_roundoff(&cfg, &batch, k + 1, 1000 + m as u64)
                    .expect("ensemble");
                let held: Vec<_> = members.iter_mut().map(|ms| ms.pop().unwrap()).collect();
                let spread = ensemble_spread(&reference, &members, u0);
                let g = gpu.evaluate(&cfg, &batch).expect("gpu");
                for i in 0..batch.len() {
                    if reference[i].diverged
                        || g[i].diverged
                        || held[i].diverged
                        || spread[i].diverged > 0
                    {
                        continue;
                    }
                    let (r, gv, hv) = (
                        reference[i].metrics.to_array(),
                        g[i].metrics.to_array(),
                        held[i].metrics.to_array(),
                    );
                    for j in 0..METRIC_COUNT {
                        let s = spread[i].spread[j];
                        if s <= 1e-5 || !s.is_finite() {
                            continue;
                        }
                        gpu_ratio.push(metric_diff(j, gv[j], r[j], u0) / s);
                        held_ratio.push(metric_diff(j, hv[j], r[j], u0) / s);
                    }
                }
            }
            gpu_ratio.sort_by(f64::total_cmp);
            held_ratio.sort_by(f64::total_cmp);
            let over = |v: &[f64]| v.iter().filter(|&&x| x > 1.0).count();
            let qs = |v: &[f64]| {
                format!(
                    "{:.2} {:.2} {:.2} {:.2}",
                    quantile(v, 0.5),
                    quantile(v, 0.9),
                    quantile(v, 0.99),
                    v.last().copied().unwrap_or(f64::NAN)
                )
            };
            println!(
                "| {label} | {road:?} | {} | {} ({:.1} %) | {} ({:.1} %) | {} | {} | {:.2} |",
                gpu_ratio.len(),
                over(&gpu_ratio),
                100.0 * over(&gpu_ratio) as f64 / gpu_ratio.len().max(1) as f64,
                over(&held_ratio),
                100.0 * over(&held_ratio) as f64 / held_ratio.len().max(1) as f64,
                qs(&gpu_ratio),
                qs(&held_ratio),
                quantile(&gpu_ratio, 0.5) / quantile(&held_ratio, 0.5)
            );
        }
    }
    println!(
        "\nρ: the GPU's median ratio over the held-out member's, the factor by which the \
         kernel's roundoff exceeds the ensemble's; 1/(K + 1) = {:.1} %; metrics: {}",
        100.0 / (k + 1) as f64,
        METRIC_NAMES
            .iter()
            .map(|m| m.0)
            .collect::<Vec<_>>()
            .join(", ")
    );
}
