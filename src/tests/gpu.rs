//! The GPU backend on a real adapter (lavapipe in CI): agreement with the
//! CPU reference, batch splitting, tracing, divergence and device loss.
//! Under CI (CI=true) a missing adapter fails these tests; elsewhere they
//! say loudly that they were skipped.

use super::common;

use std::sync::Arc;

use crate::config::Config;
use crate::engine::gpu::{GpuBackend, GpuError};
use crate::engine::sampling::random_lanes;
use crate::engine::{BatchEvaluator, CpuBackend, EngineError, Lane};
use crate::model::maneuver::ManeuverKind;
use crate::model::network::{preset, presets};
use crate::studies::crosscheck::{
    run_crosscheck, tolerance_of, CrosscheckOptions, ENSEMBLE, SPREAD_FACTOR,
};

fn gpu() -> Option<GpuBackend> {
    match GpuBackend::new() {
        Ok(g) => Some(g),
        Err(e) => {
            assert!(!common::under_ci(), "CI: a GPU test found no adapter: {e}");
            eprintln!("SKIPPED (no GPU adapter; install mesa-vulkan-drivers for lavapipe): {e}");
            None
        }
    }
}

fn preset_topologies() -> Vec<Arc<crate::model::network::Topology>> {
    presets().into_iter().map(Arc::new).collect()
}

fn bits(r: &[crate::LaneResult]) -> Vec<Vec<u64>> {
    r.iter()
        .map(|x| x.metrics.to_array().iter().map(|v| v.to_bits()).collect())
        .collect()
}

/// The crosscheck's verdict, the one rule for every GPU comparison: each
/// metric of each lane within max(tolerance, C · its f32 roundoff
/// ensemble's spread), no lane left out, no divergence on one side only.
fn assert_crosscheck_passes(report: &crate::studies::crosscheck::CrosscheckReport) {
    for (name, d) in &report.verdict.metrics {
        assert_eq!(
            d.failed_lanes, 0,
            "{name}: {} lane(s) beyond max(tolerance, {} × spread); worst {:.3} of the threshold",
            d.failed_lanes, SPREAD_FACTOR, d.worst_ratio
        );
        assert!(d.max_threshold.is_finite(), "{name}: {d:?}");
    }
    assert_eq!(report.verdict.divergence_mismatches, 0);
    assert_eq!(report.verdict.ensemble_divergences, 0);
    assert!(report.verdict.pass);
}

fn crosscheck(
    g: &mut GpuBackend,
    cfg: &Config,
    lanes: usize,
    seed: u64,
) -> crate::studies::crosscheck::CrosscheckReport {
    let adapter = g.adapter().clone();
    let opts = CrosscheckOptions {
        probes: false,
        ..CrosscheckOptions::new(lanes, seed)
    };
    let report = run_crosscheck(g, adapter, cfg, opts).expect("crosscheck");
    let table = report.table();
    eprintln!("{table}");
    // The allowance line names what the ratio is compared with.
    assert!(table.contains("the threshold is 20×"), "{table}");
    assert_eq!(report.lanes, lanes);
    assert_eq!(report.ensemble, ENSEMBLE);
    report
}

#[test]
fn gpu_matches_the_cpu_reference_on_512_random_lanes_over_the_box() {
    let Some(mut g) = gpu() else { return };
    let report = crosscheck(&mut g, &Config::default(), 512, 1);
    assert_crosscheck_passes(&report);
}

#[test]
fn gpu_matches_the_cpu_reference_within_its_roundoff_spread_on_a_class_f_road() {
    // Rough enough that wheels leave the road, some lanes diverge on both
    // sides and roundoff alone moves some metrics beyond the tolerance:
    // there the ensemble's spread sets the threshold.
    let Some(mut g) = gpu() else { return };
    let mut cfg = Config::default();
    cfg.road.class = Some(crate::model::road::RoadClass::F);
    let report = crosscheck(&mut g, &cfg, 256, 2);
    assert_crosscheck_passes(&report);
    assert!(report.verdict.spread_lanes > 0, "{}", report.table());
}

#[test]
fn splitting_a_batch_in_lanes_and_time_changes_no_bit() {
    let Some(mut g) = gpu() else { return };
    let mut cfg = Config::default();
    cfg.maneuver.duration_s = Some(1.0);
    let lanes = random_lanes(40, 7, &cfg.suspension, &preset_topologies(), &[1, 2, 3]);
    let whole = g.evaluate(&cfg, &lanes).expect("whole");
    g.max_lanes_per_chunk = 7;
    g.steps_per_submit = 37;
    g.adaptive_submissions = false;
    let split = g.evaluate(&cfg, &lanes).expect("split");
    assert_eq!(bits(&whole), bits(&split));
    // Mixed topologies in one batch equal each lane on its own.
    g.max_lanes_per_chunk = 65_536;
    g.steps_per_submit = 250;
    g.adaptive_submissions = true;
    for i in [0usize, 4, 13, 39] {
        let alone = g.evaluate(&cfg, &lanes[i..i + 1]).expect("alone");
        assert_eq!(
            bits(&alone),
            bits(&whole[i..i + 1]),
            "lane {i} ({})",
            lanes[i].topology.name
        );
    }
}

#[test]
fn a_traced_lane_history_ends_in_the_reported_state() {
    let Some(mut g) = gpu() else { return };
    let mut cfg = Config::default();
    cfg.maneuver.duration_s = Some(1.0);
    let lanes = random_lanes(5, 3, &cfg.suspension, &preset_topologies(), &[4]);
    let (results, traces) = g
        .evaluate_traced(&cfg, &lanes, &[1, 3], 10)
        .expect("traced");
    assert_eq!(traces.len(), 2);
    for i in [1usize, 3] {
        let rows = &traces[&i];
        assert_eq!(rows.len(), 101, "t = 0, 0.01, …, 1.0 s");
        assert_eq!(rows[0].1[0], 20.0);
        let last = rows.last().unwrap();
        assert!((last.0 - 1.0).abs() < 1e-12);
        assert_eq!(
            last.1[0], results[i].metrics.final_speed,
            "final speed is the last traced u"
        );
        let ts = GpuBackend::trace_to_timeseries(&cfg, &lanes[i], rows, 10, 10).expect("series");
        assert_eq!(ts.rows.len(), 101);
    }
}

#[test]
fn a_lane_that_rolls_over_is_reported_as_diverged_on_both_backends() {
    let Some(mut g) = gpu() else { return };
    let mut cfg = Config::default();
    cfg.maneuver.kind = ManeuverKind::StepSteer;
    cfg.maneuver.speed = 40.0;
    cfg.maneuver.steer_deg = 20.0;
    cfg.vehicle.h2 = 2.5; // a very tall vehicle
                          // (whose geometric transfer would exceed what the model accepts)
    cfg.vehicle.geometric_load_transfer = false;
    cfg.maneuver.duration_s = Some(3.0);
    let lanes = vec![Lane {
        topology: Arc::new(preset("passive").unwrap()),
        params: cfg.suspension,
        road_seed: 1,
    }];
    let c = CpuBackend::new().evaluate(&cfg, &lanes).expect("cpu");
    let r = g.evaluate(&cfg, &lanes).expect("gpu");
    assert!(
        c[0].diverged && r[0].diverged,
        "cpu {:?} gpu {:?}",
        c[0],
        r[0]
    );
    let (tc, tg) = (c[0].diverged_at_s.unwrap(), r[0].diverged_at_s.unwrap());
    assert!(
        (tc - tg).abs() <= 0.02,
        "diverged at {tc} s (cpu) and {tg} s (gpu)"
    );
    assert!(r[0].metrics.body_acc_rms.is_nan());
}

#[test]
fn a_destroyed_device_is_a_typed_error_not_a_hang() {
    let Some(mut g) = gpu() else { return };
    let cfg = Config::default();
    let lanes = random_lanes(2, 1, &cfg.suspension, &preset_topologies(), &[1]);
    g.destroy();
    match g.evaluate(&cfg, &lanes) {
        Err(EngineError::Gpu(GpuError::DeviceLost(_))) => {}
        other => panic!("expected DeviceLost, got {other:?}"),
    }
}

#[test]
fn a_million_lanes_run_in_one_call() {
    let Some(mut g) = gpu() else { return };
    let mut cfg = Config::default();
    cfg.maneuver.duration_s = Some(0.004); // 5 samples per lane
    cfg.initial.heave_m = 0.01; // something to integrate from t = 0
    let topologies = preset_topologies();
    let n = 1_000_000;
    let lanes: Vec<Lane> = (0..n)
        .map(|i| Lane {
            topology: topologies[i % 9].clone(),
            params: cfg.suspension,
            road_seed: 1 + (i as u64 % 4),
        })
        .collect();
    let results = g.evaluate(&cfg, &lanes).expect("a million lanes");
    assert_eq!(results.len(), n);
    assert!(results.iter().all(|r| !r.diverged));
    let spot: Vec<usize> = vec![0, 1, 8, 65_535, 65_536, 131_073, 500_000, 999_999];
    let cpu = CpuBackend::new()
        .evaluate(
            &cfg,
            &spot.iter().map(|&i| lanes[i].clone()).collect::<Vec<_>>(),
        )
        .expect("cpu");
    for (k, &i) in spot.iter().enumerate() {
        let (a, b) = (cpu[k].metrics.body_acc_rms, results[i].metrics.body_acc_rms);
        assert!((a - b).abs() <= 1e-3 * a.abs(), "lane {i}: cpu {a} gpu {b}");
        // Identical lanes (same topology and seed) give identical results.
        if i >= 36 {
            assert_eq!(
                results[i].metrics.to_array().map(f64::to_bits),
                results[i % 36].metrics.to_array().map(f64::to_bits)
            );
        }
    }
}

/// The absolute difference (in a metric's own unit) below which two
/// values are equal: on a straight run the yaw acceleration, and with it
/// the seat's weighted yaw, is zero up to rounding (about 1e-17 rad/s² in
/// f64, 1e-12 to 1e-8 in f32), where a relative difference means nothing.
/// 1e-6 is far below any metric's physical resolution (ISO 2631-1's
/// perception threshold is about 0.01 m/s²).
const ROUNDOFF_FLOOR: f64 = 1e-6;

#[test]
fn a_run_past_the_first_road_texture_row_matches_the_cpu() {
    let Some(mut g) = gpu() else { return };
    // 40 m/s for 6 s reaches 241 m: beyond the 4096 stations (204.8 m) of
    // the road texture's first row. A class-A road and default parameters
    // keep every wheel on the road (where a wheel lifts off, the metrics are
    // chaotic and f32 against f64 is not a fair test).
    let mut cfg = Config::default();
    cfg.maneuver.kind = ManeuverKind::Straight;
    cfg.maneuver.speed = 40.0;
    cfg.maneuver.duration_s = Some(6.0);
    cfg.road.class = Some(crate::model::road::RoadClass::A);
    let lanes: Vec<Lane> = ["passive", "L2", "L4", "L6", "L8"]
        .iter()
        .zip([5u64, 6, 7, 8, 9])
        .map(|(name, seed)| Lane {
            topology: Arc::new(preset(name).unwrap()),
            params: cfg.suspension,
            road_seed: seed,
        })
        .collect();
    let c = CpuBackend::new().evaluate(&cfg, &lanes).expect("cpu");
    let r = g.evaluate(&cfg, &lanes).expect("gpu");
    for (i, (a, b)) in c.iter().zip(&r).enumerate() {
        assert!(!a.diverged && !b.diverged, "lane {i}");
        assert!(a.metrics.ltr_peak < 0.9, "lane {i}: a wheel lifts off");
        for ((name, _), (x, y)) in crate::engine::metrics::METRIC_NAMES
            .iter()
            .zip(a.metrics.to_array().into_iter().zip(b.metrics.to_array()))
        {
            assert!(
                (x - y).abs() <= tolerance_of(name) * x.abs() + ROUNDOFF_FLOOR,
                "lane {i} {name}: cpu {x} gpu {y}"
            );
        }
    }
}

#[test]
fn the_gpu_mirrors_the_time_frame_road_the_metrics_window_and_the_papers_load_transfer() {
    let Some(mut g) = gpu() else { return };
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/liu2023.toml");
    let mut cfg = Config::from_toml_file(&path).expect("configs/liu2023.toml");
    cfg.metrics.start_s = 0.3;
    cfg.road.gd_n0 = Some(1e-4);
    let report = crosscheck(&mut g, &cfg, 128, 3);
    assert_crosscheck_passes(&report);
}

#[test]
fn indexed_elements_reach_the_gpu_with_values_of_their_own() {
    let Some(mut g) = gpu() else { return };
    // Networks of the search with two springs and two dampers, each element
    // its own value; the same batch on both backends, and again with one
    // indexed value changed. A backend that ignored the indexed values (or
    // shared one lane model between lanes that differ only in them) fails.
    let mut cfg = Config::default();
    cfg.maneuver.kind = ManeuverKind::Straight;
    cfg.maneuver.duration_s = Some(3.0);
    cfg.road.class = Some(crate::model::road::RoadClass::A);
    let budget = crate::model::network::Budget::parse("b=1,k=2,c=2").unwrap();
    let nets: Vec<_> = crate::model::network::enumerate(budget, true, 10_000)
        .unwrap()
        .into_iter()
        .filter(|e| e.expression.contains("k2") && e.expression.contains("c2"))
        .take(6)
        .collect();
    assert_eq!(nets.len(), 6);
    let mut lanes = Vec::new();
    for (i, e) in nets.iter().enumerate() {
        let topology = Arc::new(crate::model::network::resolve(&e.expression).unwrap());
        for k2f in [8_000.0, 21_000.0] {
            let mut params = cfg.suspension;
            for (name, v) in [
                ("k1f", 15_000.0),
                ("k1r", 14_000.0),
                ("k2r", 9_000.0),
                ("c1f", 900.0),
                ("c1r", 1100.0),
                ("c2f", 2500.0),
                ("c2r", 2200.0),
                ("b1f", 300.0),
                ("b1r", 250.0),
            ] {
                params.set(name, v).unwrap();
            }
            params.set("k2f", k2f).unwrap();
            lanes.push(Lane {
                topology: topology.clone(),
                params,
                road_seed: 3 + i as u64,
            });
        }
    }
    let c = CpuBackend::new().evaluate(&cfg, &lanes).expect("cpu");
    let r = g.evaluate(&cfg, &lanes).expect("gpu");
    for (i, (a, b)) in c.iter().zip(&r).enumerate() {
        assert!(!a.diverged && !b.diverged, "lane {i}");
        for ((name, _), (x, y)) in crate::engine::metrics::METRIC_NAMES
            .iter()
            .zip(a.metrics.to_array().into_iter().zip(b.metrics.to_array()))
        {
            assert!(
                (x - y).abs() <= tolerance_of(name) * x.abs() + ROUNDOFF_FLOOR,
                "{} k2f lane {i} {name}: cpu {x} gpu {y}",
                lanes[i].topology.expression
            );
        }
    }
    // k2f moves the body: the pairs differ on both backends.
    for (k, (cpu, gpu)) in c.chunks(2).zip(r.chunks(2)).enumerate() {
        for side in [cpu, gpu] {
            let (a, b) = (side[0].metrics.body_acc_rms, side[1].metrics.body_acc_rms);
            assert!(
                (a - b).abs() > 1e-4 * a,
                "{}: k2f changed nothing ({a} {b})",
                nets[k].expression
            );
        }
    }
}

/// A set stop flag stops a GPU batch after its first submission with
/// `Interrupted`; cleared, the same backend gives the batch's results bit
/// for bit as a fresh one does.
#[test]
fn a_stop_flag_stops_a_gpu_batch_and_clearing_it_runs_the_batch() {
    use std::sync::atomic::{AtomicBool, Ordering};
    let Some(mut g) = gpu() else { return };
    let mut cfg = Config::default();
    cfg.maneuver.duration_s = Some(0.5);
    let lanes = random_lanes(16, 3, &cfg.suspension, &preset_topologies(), &[1, 2]);
    let stop = Arc::new(AtomicBool::new(true));
    g.set_stop(Some(stop.clone()));
    let e = g.evaluate(&cfg, &lanes).unwrap_err();
    assert!(matches!(e, EngineError::Gpu(GpuError::Interrupted)), "{e}");
    assert!(e.is_interrupted());
    stop.store(false, Ordering::Relaxed);
    let whole = g.evaluate(&cfg, &lanes).expect("a batch that runs");
    let mut fresh = gpu().expect("a second device");
    assert_eq!(
        bits(&whole),
        bits(&fresh.evaluate(&cfg, &lanes).expect("a batch"))
    );
}
