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
    let q = isdlab::studies::quarter_car::front_corner(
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

/// One lane's history as (t, u, v, ω_i) rows, on either backend.
fn history(
    gpu: Option<&mut GpuBackend>,
    cfg: &Config,
    lane: &Lane,
) -> Vec<(f64, f64, f64, [f64; 4])> {
    use isdlab::engine::state::{OMEGA, U, V};
    let rows: Vec<(f64, isdlab::engine::state::State)> = match gpu {
        Some(g) => {
            let (_, traces) = g
                .evaluate_traced(cfg, std::slice::from_ref(lane), &[0], 1)
                .expect("gpu traced");
            traces[&0].clone()
        }
        None => {
            let ctx = isdlab::engine::dynamics::ModelContext::new(cfg);
            let road = isdlab::engine::cpu::make_road(cfg, &ctx, lane.road_seed).expect("road");
            let (_, ts) = isdlab::engine::cpu::simulate_lane(
                cfg,
                &ctx,
                lane,
                &road,
                isdlab::engine::cpu::RunOptions {
                    record_every: Some(1),
                },
            )
            .expect("simulate");
            let ts = ts.expect("series");
            let t = ts.column("time_s").unwrap();
            let cols: Vec<Vec<f64>> = isdlab::engine::state::state_names()
                .iter()
                .map(|n| ts.column(n).unwrap())
                .collect();
            (0..t.len())
                .map(|k| {
                    let mut x = [0.0; isdlab::engine::state::N_STATE];
                    for (j, c) in cols.iter().enumerate() {
                        x[j] = c[k];
                    }
                    (t[k], x)
                })
                .collect()
        }
    };
    rows.iter()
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
    for class in [None, Some(isdlab::model::road::RoadClass::B)] {
        let mut cfg = common::flat(ManeuverKind::BrakeToStop);
        cfg.road.class = class;
        let lane = &lanes(&cfg, "passive", 1..=1)[0];
        let rows = history(gpu.as_deref_mut(), &cfg, lane);
        let case = format!("brake-to-stop, road {class:?}");
        let (t_stop, u_min) = assert_stays_stopped(name, &case, &rows);
        assert!(t_stop < 7.0, "{name} {case}: stopped at {t_stop} s");
        assert!(u_min >= -1e-3, "{name} {case}: u fell to {u_min} m/s");
    }
    let mut cfg = Config::default();
    cfg.suspension.set("bf", 100.0).unwrap();
    cfg.suspension.set("br", 100.0).unwrap();
    cfg.maneuver.duration_s = Some(4.5);
    let lane = &lanes(&cfg, "L2", 1..=1)[0];
    let rows = history(gpu, &cfg, lane);
    let (t_stop, _) = assert_stays_stopped(name, "L2 step-steer-brake", &rows);
    assert!(t_stop < 4.0, "{name}: L2 stopped at {t_stop} s");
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
