//! The same physics assertions on every backend: the CPU reference and the
//! GPU (lavapipe in CI). Under CI (CI=true) a missing GPU adapter fails;
//! elsewhere the GPU half says loudly that it was skipped.

use super::common;

use std::sync::Arc;

use crate::config::Config;
use crate::engine::gpu::GpuBackend;
use crate::engine::{BatchEvaluator, CpuBackend, Lane, LaneResult};
use crate::model::maneuver::ManeuverKind;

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
    // quarter-car (mean of 20 road seeds). Measured on both backends: SWS
    // 2.6 % and DTL 1.9 % below the quarter-car (the full car couples its
    // corners through pitch, roll and the bars); the bounds are about 3×.
    let mut cfg = Config::default();
    cfg.maneuver.kind = ManeuverKind::Straight;
    cfg.road.fade_start_m = cfg.vehicle.wheelbase();
    cfg.road.fade_in_m = Some(0.0);
    let r = backend
        .evaluate(&cfg, &lanes(&cfg, "passive", 1..=20))
        .expect("evaluate");
    let mean = |f: &dyn Fn(&LaneResult) -> f64| r.iter().map(f).sum::<f64>() / r.len() as f64;
    let q = crate::studies::quarter_car::front_corner(
        &cfg,
        &common::topology("passive"),
        &cfg.suspension,
    )
    .expect("Y(s)");
    let sws = mean(&|x| x.metrics.sws_rms);
    let dtl = mean(&|x| x.metrics.dtl_rms);
    eprintln!(
        "{name}: quarter-car SWS {sws:.5} / {:.5} = {:.4}, DTL {dtl:.5} / {:.5} = {:.4}",
        q.sws,
        sws / q.sws,
        q.dtl_kn,
        dtl / q.dtl_kn
    );
    assert!(
        (sws / q.sws - 1.0).abs() < 0.08,
        "{name}: SWS {sws} vs {}",
        q.sws
    );
    assert!(
        (dtl / q.dtl_kn - 1.0).abs() < 0.06,
        "{name}: DTL {dtl} vs {}",
        q.dtl_kn
    );
}

/// Speed below which the car counts as standing still, m/s.
const STANDSTILL: f64 = 1e-3;

/// The history of `topology` on `cfg` (its suspension and road seed) as
/// (t, u, v, ω_i) rows, on the GPU when given, else on the CPU reference.
fn history(
    gpu: Option<&mut GpuBackend>,
    cfg: &Config,
    topology: &str,
) -> Vec<(f64, f64, f64, [f64; 4])> {
    use crate::engine::state::{OMEGA, U, V};
    match gpu {
        Some(g) => {
            let lane = lanes(cfg, topology, cfg.road.seed..=cfg.road.seed);
            let (_, traces) = g.evaluate_traced(cfg, &lane, &[0], 1).expect("gpu traced");
            traces[&0]
                .iter()
                .map(|(t, x)| {
                    (
                        *t,
                        x[U],
                        x[V],
                        [x[OMEGA], x[OMEGA + 1], x[OMEGA + 2], x[OMEGA + 3]],
                    )
                })
                .collect()
        }
        None => {
            let (_, ts) = common::run(cfg, topology);
            let c = |name: &str| common::col(&ts, name);
            let (t, u, v) = (c("time_s"), c("u_mps"), c("v_mps"));
            let w: Vec<Vec<f64>> = ["fl", "fr", "rl", "rr"]
                .iter()
                .map(|k| c(&format!("omega_{k}_radps")))
                .collect();
            (0..t.len())
                .map(|k| (t[k], u[k], v[k], [w[0][k], w[1][k], w[2][k], w[3][k]]))
                .collect()
        }
    }
}

/// With the brakes on, a car that has come to rest stays at rest: from the
/// first sample whose speed |(u, v)| is below 1e-3 m/s on, |u| ≤ 1e-3 m/s
/// and every |ω_i| ≤ 1e-2 rad/s (the brake holds each wheel; nothing
/// drives it backwards). Returns (time of standstill, smallest u over the
/// run).
fn assert_stays_stopped(name: &str, case: &str, rows: &[(f64, f64, f64, [f64; 4])]) -> (f64, f64) {
    let stop = rows
        .iter()
        .position(|r| r.1.hypot(r.2) < STANDSTILL)
        .unwrap_or_else(|| panic!("{name} {case}: never stops"));
    for &(t, u, _, w) in &rows[stop..] {
        assert!(
            u.abs() <= 1e-3,
            "{name} {case}: t {t}: u = {u} m/s after standstill"
        );
        for (i, wi) in w.iter().enumerate() {
            assert!(
                wi.abs() <= 1e-2,
                "{name} {case}: t {t}: ω_{i} = {wi} rad/s after standstill"
            );
        }
    }
    let u_min = rows.iter().map(|r| r.1).fold(f64::INFINITY, f64::min);
    (rows[stop].0, u_min)
}

/// The standstill assertions on one backend: a straight stop on a flat and
/// on a class-B road (where u never falls below −1e-3 m/s), and the
/// step-steer-brake of L2 with b = 100 kg, which spins to rest.
fn standstill_suite(mut gpu: Option<&mut GpuBackend>) {
    let name = if gpu.is_some() { "gpu" } else { "cpu" };
    for class in [None, Some(crate::model::road::RoadClass::B)] {
        let mut cfg = common::flat(ManeuverKind::BrakeToStop);
        cfg.road.class = class;
        let rows = history(gpu.as_deref_mut(), &cfg, "passive");
        let case = format!("brake-to-stop, road {class:?}");
        let (t_stop, u_min) = assert_stays_stopped(name, &case, &rows);
        assert!(t_stop < 7.0, "{name} {case}: stopped at {t_stop} s");
        assert!(u_min >= -1e-3, "{name} {case}: u fell to {u_min} m/s");
    }
    let mut cfg = Config::default();
    cfg.suspension.set("bf", 100.0).unwrap();
    cfg.suspension.set("br", 100.0).unwrap();
    cfg.maneuver.duration_s = Some(4.5);
    let rows = history(gpu, &cfg, "L2");
    let (t_stop, _) = assert_stays_stopped(name, "L2 step-steer-brake", &rows);
    assert!(t_stop < 4.0, "{name}: L2 stopped at {t_stop} s");
    // While the car still slides (u > 2 m/s), the inner wheels lock and the
    // brake holds them at rest with the torque their tires need: |ω| < 1e-3
    // rad/s (measured on the cpu: 0.73 s for fl, 0.91 s for rl). A brake that
    // only fades near ω = 0 (T·tanh(ω/ω_ε)) lets them creep at 0.1–0.5 rad/s.
    let held = |i: usize| {
        rows.iter()
            .filter(|r| r.1 > 2.0 && r.3[i].abs() < 1e-3)
            .count() as f64
            * 1e-3
    };
    assert!(
        held(0) > 0.5 && held(2) > 0.5,
        "{name}: locked wheels held for {} s (fl) and {} s (rl)",
        held(0),
        held(2)
    );
}

#[test]
fn a_braked_car_that_stops_stays_stopped_on_the_cpu() {
    standstill_suite(None);
}

#[test]
fn a_braked_car_that_stops_stays_stopped_on_the_gpu() {
    match GpuBackend::new() {
        Ok(mut g) => standstill_suite(Some(&mut g)),
        Err(e) => {
            assert!(!common::under_ci(), "CI: a GPU test found no adapter: {e}");
            eprintln!("SKIPPED (no GPU adapter; install mesa-vulkan-drivers for lavapipe): {e}");
        }
    }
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

/// A set stop flag stops a batch with `Interrupted` (exit status 130 on the
/// command line, KeyboardInterrupt in Python) and nothing else; cleared,
/// the same backend runs the batch whole.
#[test]
fn a_stop_flag_stops_a_batch_and_clearing_it_runs_the_batch() {
    use std::sync::atomic::{AtomicBool, Ordering};
    let mut cfg = Config::default();
    cfg.maneuver.duration_s = Some(0.2);
    let lanes = lanes(&cfg, "L4", 1..=4);
    let mut cpu = CpuBackend::new();
    let stop = Arc::new(AtomicBool::new(true));
    cpu.set_stop(Some(stop.clone()));
    let e = cpu.evaluate(&cfg, &lanes).unwrap_err();
    assert!(matches!(e, crate::engine::EngineError::Interrupted), "{e}");
    assert_eq!(
        crate::app::AppError::from(e).kind(),
        crate::app::ErrorKind::Interrupted
    );
    stop.store(false, Ordering::Relaxed);
    let whole = cpu.evaluate(&cfg, &lanes).expect("a batch that runs");
    let fresh = CpuBackend::new().evaluate(&cfg, &lanes).expect("a batch");
    assert_eq!(whole.len(), 4);
    for (a, b) in whole.iter().zip(&fresh) {
        assert_eq!(a.metrics.to_array(), b.metrics.to_array());
    }
}
