//! Continuity of every metric in its inputs, on the CPU reference: the
//! crosscheck's lanes (random parameter sets over the optimisation box, every
//! preset topology, step-steer-brake and fishhook-brake), each run five
//! times: as given, with the initial speed changed by ±1e-7 relative, and
//! with both brake torques changed by ±1e-7 relative. Prints, per
//! configuration and metric, the worst relative response of the four probes
//! (the sensitivity the crosscheck allows for) and the lane it came from, as
//! a Markdown table, and counts the lanes beyond each metric's continuity
//! bound (`MetricSpec::continuity`, from the metric schema).
//!
//! ```sh
//! cargo run --release --example continuity            # 512 lanes, defaults and configs/liu2023.toml
//! cargo run --release --example continuity -- 64 7    # 64 lanes, seed 7
//! ```

use isdlab::config::Config;
use isdlab::engine::metrics::{METRICS, METRIC_COUNT, METRIC_NAMES};
use isdlab::engine::{BatchEvaluator, CpuBackend};
use isdlab::studies::crosscheck::{crosscheck_batches, sensitivities, PERTURBATION};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let lanes: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(512);
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let liu = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/liu2023.toml");
    let configs = [
        ("defaults", Config::default()),
        (
            "configs/liu2023.toml",
            Config::load(Some(&liu), &Default::default()).expect("configs/liu2023.toml"),
        ),
    ];
    let mut cpu = CpuBackend::new();
    println!(
        "Worst relative response of each metric to a {PERTURBATION:.0e} relative change of the \
         initial speed or of the brake torques (±), {lanes} lanes (seed {seed}), CPU reference (f64)\n"
    );
    let names: Vec<&str> = configs.iter().map(|c| c.0).collect();
    println!("| metric | {} |", names.join(" | "));
    println!("|---|{}", "---|".repeat(configs.len()));
    let mut worst: Vec<Vec<(f64, String)>> =
        vec![vec![(0.0f64, String::new()); METRIC_COUNT]; configs.len()];
    let mut diverged = vec![0usize; configs.len()];
    let mut over = vec![0usize; configs.len()];
    for (c, (_, base)) in configs.iter().enumerate() {
        for (cfg, batch) in crosscheck_batches(base, lanes, seed) {
            let results = cpu.evaluate(&cfg, &batch).expect("reference");
            diverged[c] += results.iter().filter(|r| r.diverged).count();
            let sens = sensitivities(&mut cpu, &cfg, &batch, &results).expect("probes");
            for (i, s) in sens.iter().enumerate() {
                if (0..METRIC_COUNT).any(|k| METRICS[k].continuity.is_some_and(|b| s[k] > b)) {
                    over[c] += 1;
                }
                for k in 0..METRIC_COUNT {
                    if s[k] > worst[c][k].0 {
                        worst[c][k] = (
                            s[k],
                            format!("{} {}", batch[i].topology.name, cfg.maneuver.kind.name()),
                        );
                    }
                }
            }
        }
    }
    for (k, (name, _)) in METRIC_NAMES.iter().enumerate() {
        let cells: Vec<String> = worst
            .iter()
            .map(|w| format!("{:.2e} ({})", w[k].0, w[k].1))
            .collect();
        println!("| {name} | {} |", cells.join(" | "));
    }
    println!(
        "\nlanes that diverged: {diverged:?}; lanes beyond 1e-4 (RMS) or 1e-3 (peak): {over:?}"
    );
}
