//! Same inputs, bit-identical metrics; a batch equals its lanes run one by one.

use super::common;
use common::*;

use crate::config::Config;
use crate::engine::cpu::{make_road, simulate_lane, RunOptions};
use crate::engine::dynamics::ModelContext;
use crate::engine::{BatchEvaluator, CpuBackend, Lane};
use crate::model::network::PRESET_NAMES;

fn bits(m: &crate::Metrics) -> Vec<u64> {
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
        p.set("kf", 30_000.0 * next()).unwrap();
        p.set("kr", 30_000.0 * next()).unwrap();
        p.set("cf", 5000.0 * next()).unwrap();
        p.set("cr", 5000.0 * next()).unwrap();
        p.set("bf", 5000.0 * next()).unwrap();
        p.set("br", 5000.0 * next()).unwrap();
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

/// A run rounding as f32 would (the crosscheck's ensemble member) is
/// reproducible from its seed, differs between seeds, and stays within a
/// few thousand f32 roundoffs of the reference on a smooth lane; the
/// ensemble of a batch is its lanes' members run one by one.
#[test]
fn roundoff_members_repeat_by_seed_and_stay_near_the_reference() {
    use crate::engine::roundoff::F32Roundoff;
    let mut cfg = Config::default();
    cfg.maneuver.duration_s = Some(1.5);
    let lane = Lane {
        topology: topology("L4"),
        params: cfg.suspension,
        road_seed: 1,
    };
    let ctx = ModelContext::new(&cfg);
    let road = make_road(&cfg, &ctx, 1).unwrap();
    let member = |seed: u64| {
        let opts = RunOptions {
            roundoff: Some(seed),
            ..RunOptions::default()
        };
        simulate_lane(&cfg, &ctx, &lane, &road, opts).unwrap().0
    };
    let (reference, _) = simulate_lane(&cfg, &ctx, &lane, &road, RunOptions::default()).unwrap();
    let (a, b, c) = (member(5), member(5), member(6));
    assert_eq!(bits(&a.metrics), bits(&b.metrics));
    assert_ne!(bits(&a.metrics), bits(&c.metrics));
    let (r, x) = (reference.metrics.to_array(), a.metrics.to_array());
    let mut moved = 0;
    for (k, (name, _)) in crate::engine::metrics::METRIC_NAMES.iter().enumerate() {
        let rel = (x[k] - r[k]).abs() / r[k].abs().max(1e-12);
        // 1e-4 is about 1 700 times f32's unit roundoff.
        assert!(rel <= 1e-4, "{name}: {} vs {} ({rel:.2e})", x[k], r[k]);
        moved += (rel > 0.0) as usize;
    }
    assert!(moved >= 5, "the rounding moved only {moved} metrics");
    // The backend's ensemble: member j of lane i from member_seed(seed, i, j).
    let lanes = vec![lane.clone(), lane.clone()];
    let ens = CpuBackend::new()
        .evaluate_roundoff(&cfg, &lanes, 3, 11)
        .expect("ensemble");
    assert_eq!((ens.len(), ens[0].len()), (2, 3));
    for (i, runs) in ens.iter().enumerate() {
        for (j, run) in runs.iter().enumerate() {
            let one = member(F32Roundoff::member_seed(11, i, j));
            assert_eq!(
                bits(&one.metrics),
                bits(&run.metrics),
                "lane {i} member {j}"
            );
        }
    }
    // Evaluated chunk by chunk (the crosscheck's way), the same bits.
    let second = CpuBackend::new()
        .evaluate_roundoff_at(&cfg, &lanes[1..], 1, 3, 11)
        .expect("chunk");
    for (j, run) in second[0].iter().enumerate() {
        assert_eq!(bits(&run.metrics), bits(&ens[1][j].metrics), "member {j}");
    }
}
