//! Same inputs, bit-identical metrics; a batch equals its lanes run one by one.

mod common;
use common::*;

use isdlab::config::Config;
use isdlab::engine::cpu::{make_road, simulate_lane, RunOptions};
use isdlab::engine::dynamics::ModelContext;
use isdlab::engine::{BatchEvaluator, CpuBackend, Lane};
use isdlab::model::network::PRESET_NAMES;

fn bits(m: &isdlab::Metrics) -> Vec<u64> {
    m.to_array().iter().map(|v| v.to_bits()).collect()
}

#[test]
fn same_inputs_give_bit_identical_metrics() {
    let cfg = Config::default();
    let (a, _) = run(&cfg, "L4");
    let (b, _) = run(&cfg, "L4");
    assert_eq!(bits(&a.metrics), bits(&b.metrics));
}

#[test]
fn a_batch_of_64_lanes_equals_64_single_runs() {
    let mut cfg = Config::default();
    cfg.maneuver.duration_s = Some(1.5);
    let mut lanes = Vec::new();
    let mut state = 0x9E37_79B9_7F4A_7C15_u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for i in 0..64 {
        let mut p = cfg.suspension;
        p.spring_front = Some(30_000.0 * next());
        p.spring_rear = Some(30_000.0 * next());
        p.damper_front = 5000.0 * next();
        p.damper_rear = 5000.0 * next();
        p.inerter_front = 5000.0 * next();
        p.inerter_rear = 5000.0 * next();
        lanes.push(Lane {
            topology: topology(PRESET_NAMES[i % 9]),
            params: p,
            road_seed: 1 + (i as u64 % 3),
        });
    }
    let batch = CpuBackend::new().evaluate(&cfg, &lanes).expect("batch");
    let ctx = ModelContext::new(&cfg);
    for (lane, r) in lanes.iter().zip(&batch) {
        let road = make_road(&cfg, &ctx, lane.road_seed).unwrap();
        let (single, _) = simulate_lane(&cfg, &ctx, lane, &road, RunOptions::default()).unwrap();
        assert_eq!(
            bits(&single.metrics),
            bits(&r.metrics),
            "{}",
            lane.topology.name
        );
        assert_eq!(single.diverged, r.diverged);
    }
    // Different seeds are different roads: the metrics differ.
    assert_ne!(bits(&batch[0].metrics), bits(&batch[1].metrics));
}
