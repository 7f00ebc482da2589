//! The same physics assertions on every backend: the CPU reference and the
//! GPU (lavapipe in CI). Under CI (CI=true) a missing GPU adapter fails;
//! elsewhere the GPU half says loudly that it was skipped.

mod common;

use std::sync::Arc;

use isdlab::config::Config;
use isdlab::engine::gpu::GpuBackend;
use isdlab::engine::{BatchEvaluator, CpuBackend, Lane, LaneResult};
use isdlab::model::maneuver::ManeuverKind;

fn lanes(cfg: &Config, topology: &str, seeds: std::ops::RangeInclusive<u64>) -> Vec<Lane> {
    let topology = common::topology(topology);
    seeds
        .map(|road_seed| Lane {
            topology: Arc::clone(&topology),
            params: cfg.suspension,
            road_seed,
        })
        .collect()
}

fn one(backend: &mut dyn BatchEvaluator, cfg: &Config, topology: &str) -> LaneResult {
    let r = backend
        .evaluate(cfg, &lanes(cfg, topology, 1..=1))
        .expect("evaluate");
    assert!(
        !r[0].diverged,
        "{topology}: diverged at {:?}",
        r[0].diverged_at_s
    );
    r[0]
}

/// Every assertion, on one backend.
fn physics_suite(backend: &mut dyn BatchEvaluator) {
    let name = backend.backend_name();
    // Straight on a flat road: nothing moves but the car, which keeps its
    // speed (no rolling or air resistance).
    let mut cfg = common::flat(ManeuverKind::Straight);
    cfg.maneuver.duration_s = Some(2.0);
    let m = one(backend, &cfg, "L4").metrics;
    assert!(
        m.body_acc_rms < 1e-6 && m.roll_acc_rms < 1e-6,
        "{name}: {m:?}"
    );
    assert!(
        (m.final_speed - 20.0).abs() < 1e-4,
        "{name}: {}",
        m.final_speed
    );

    // Braking to a stop comes to rest and stays there.
    let cfg = common::flat(ManeuverKind::BrakeToStop);
    let m = one(backend, &cfg, "passive").metrics;
    assert!(
        m.final_speed.abs() < 1e-2,
        "{name}: final speed {}",
        m.final_speed
    );

    // A left step steer loads the outside wheels and rolls the body.
    let mut cfg = common::flat(ManeuverKind::StepSteer);
    cfg.maneuver.steer_deg = 2.0;
    cfg.maneuver.duration_s = Some(3.0);
    let m = one(backend, &cfg, "passive").metrics;
    assert!(
        m.ltr_peak > 0.1 && m.roll_angle_peak > 0.005,
        "{name}: {m:?}"
    );

    // Complete load transfer loads the tires more than the paper's share.
    let mut cfg = common::flat(ManeuverKind::BrakeToStop);
    cfg.maneuver.duration_s = Some(2.0);
    let with = one(backend, &cfg, "passive").metrics.dtl_rms;
    cfg.vehicle.geometric_load_transfer = false;
    let without = one(backend, &cfg, "passive").metrics.dtl_rms;
    assert!(
        with > 1.2 * without,
        "{name}: DTL {with} with, {without} without"
    );

    // On a rough straight road the front corner matches the linear
    // quarter-car (mean of 20 road seeds, within 12 %).
    let mut cfg = Config::default();
    cfg.maneuver.kind = ManeuverKind::Straight;
    cfg.road.fade_start_m = cfg.vehicle.wheelbase();
    cfg.road.fade_in_m = Some(0.0);
    let r = backend
        .evaluate(&cfg, &lanes(&cfg, "passive", 1..=20))
        .expect("evaluate");
    let mean = |f: &dyn Fn(&LaneResult) -> f64| r.iter().map(f).sum::<f64>() / r.len() as f64;
    let q = isdlab::studies::quarter_car::front_corner(
        &cfg,
        &common::topology("passive"),
        &cfg.suspension,
    )
    .expect("Y(s)");
    let sws = mean(&|x| x.metrics.sws_rms);
    let dtl = mean(&|x| x.metrics.dtl_rms);
    assert!(
        (sws / q.sws - 1.0).abs() < 0.12,
        "{name}: SWS {sws} vs {}",
        q.sws
    );
    assert!(
        (dtl / q.dtl_kn - 1.0).abs() < 0.12,
        "{name}: DTL {dtl} vs {}",
        q.dtl_kn
    );
}

#[test]
fn the_cpu_reference_passes_the_physics_suite() {
    physics_suite(&mut CpuBackend::new());
}

#[test]
fn the_gpu_passes_the_same_physics_suite() {
    match GpuBackend::new() {
        Ok(mut g) => physics_suite(&mut g),
        Err(e) => {
            assert!(!common::under_ci(), "CI: a GPU test found no adapter: {e}");
            eprintln!("SKIPPED (no GPU adapter; install mesa-vulkan-drivers for lavapipe): {e}");
        }
    }
}
