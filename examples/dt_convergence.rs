//! Step-size convergence of every metric against a dt = 0.125 ms reference,
//! on random lanes over the optimisation box and on the box's corners (every
//! preset topology), for step-steer-brake and fishhook-brake. Prints the
//! worst relative difference per metric and step as a Markdown table.
//!
//! ```sh
//! cargo run --release --example dt_convergence            # 36 random lanes + 576 corners
//! cargo run --release --example dt_convergence -- 18 0    # 18 random lanes, no corners
//! ```

use std::sync::Arc;

use isdlab::config::Config;
use isdlab::engine::metrics::{METRIC_COUNT, METRIC_NAMES};
use isdlab::engine::sampling::random_lanes;
use isdlab::engine::{BatchEvaluator, CpuBackend, Lane};
use isdlab::model::maneuver::ManeuverKind;
use isdlab::model::network::presets;
use isdlab::model::suspension::OPT_BOX;

fn corner_lanes(cfg: &Config) -> Vec<Lane> {
    let mut lanes = Vec::new();
    for topology in presets().into_iter().map(Arc::new) {
        for corner in 0..(1u32 << OPT_BOX.len()) {
            let mut params = cfg.suspension;
            for (bit, (name, lo, hi, _)) in OPT_BOX.iter().enumerate() {
                let v = if corner & (1 << bit) != 0 { *hi } else { *lo };
                params.set(name, v).expect("box names are parameters");
            }
            lanes.push(Lane {
                topology: topology.clone(),
                params,
                road_seed: 1 + (corner as u64 % 4),
            });
        }
    }
    lanes
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let random: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(36);
    let corners = args.get(2).map(|s| s != "0").unwrap_or(true);
    let reference_dt = 0.125e-3;
    let dts = [0.25e-3, 0.5e-3, 1e-3, 2e-3, 2.5e-3];
    let topologies: Vec<_> = presets().into_iter().map(Arc::new).collect();
    let mut backend = CpuBackend::new();
    println!(
        "| manoeuvre | dt (ms) | {} | worst |",
        METRIC_NAMES.map(|(n, _)| n).join(" | ")
    );
    println!("|---|---|{}---|", "---|".repeat(METRIC_NAMES.len()));
    for kind in [ManeuverKind::StepSteerBrake, ManeuverKind::FishhookBrake] {
        let mut cfg = Config::default();
        cfg.maneuver.kind = kind;
        let mut lanes = random_lanes(random, 7, &cfg.suspension, &topologies, &[1, 2, 3, 4]);
        if corners {
            lanes.extend(corner_lanes(&cfg));
        }
        cfg.integrator.dt = reference_dt;
        let reference = backend.evaluate(&cfg, &lanes).expect("reference run");
        for &dt in &dts {
            cfg.integrator.dt = dt;
            let results = backend.evaluate(&cfg, &lanes).expect("run");
            let mut worst = [0.0f64; METRIC_COUNT];
            for (r, q) in reference.iter().zip(&results) {
                if r.diverged || q.diverged {
                    continue;
                }
                let (a, b) = (r.metrics.to_array(), q.metrics.to_array());
                for m in 0..METRIC_COUNT {
                    let rel =
                        isdlab::studies::crosscheck::metric_diff(m, b[m], a[m], cfg.maneuver.speed);
                    if rel.is_finite() {
                        worst[m] = worst[m].max(rel);
                    }
                }
            }
            let all = worst.iter().cloned().fold(0.0, f64::max);
            println!(
                "| {} | {} | {} | {:.1e} |",
                kind.name(),
                dt * 1e3,
                worst.map(|w| format!("{w:.1e}")).join(" | "),
                all
            );
        }
    }
}
