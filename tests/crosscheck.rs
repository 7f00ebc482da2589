//! The crosscheck's verdict and the continuity it relies on, on the CPU
//! alone: deliberately wrong evaluators must fail it, an evaluator within
//! the tolerance must pass, and every metric of the reference changes
//! smoothly with the initial speed and the brake torques.

use isdlab::config::Config;
use isdlab::engine::gpu::AdapterSummary;
use isdlab::engine::metrics::{Metrics, METRIC_COUNT, METRIC_NAMES};
use isdlab::engine::{BatchEvaluator, CpuBackend, EngineError, Lane, LaneResult};
use isdlab::studies::crosscheck::{
    continuity_bound, crosscheck_batches, run_crosscheck, sensitivities, tolerance_of,
    SENSITIVITY_FACTOR,
};

/// The CPU reference with a fault applied to its results.
struct Faulty<F: FnMut(usize, &mut LaneResult)> {
    cpu: CpuBackend,
    /// Lanes evaluated so far (so the fault can pick one lane of the run).
    seen: usize,
    fault: F,
}

impl<F: FnMut(usize, &mut LaneResult)> BatchEvaluator for Faulty<F> {
    fn backend_name(&self) -> &'static str {
        "faulty"
    }

    fn evaluate(&mut self, cfg: &Config, lanes: &[Lane]) -> Result<Vec<LaneResult>, EngineError> {
        let mut r = self.cpu.evaluate(cfg, lanes)?;
        for x in r.iter_mut() {
            (self.fault)(self.seen, x);
            self.seen += 1;
        }
        Ok(r)
    }
}

fn faulty<F: FnMut(usize, &mut LaneResult)>(fault: F) -> Faulty<F> {
    Faulty {
        cpu: CpuBackend::new(),
        seen: 0,
        fault,
    }
}

const LANES: usize = 32;

fn check(candidate: &mut dyn BatchEvaluator) -> isdlab::studies::crosscheck::CrosscheckReport {
    run_crosscheck(
        candidate,
        AdapterSummary::without_adapter("test evaluator"),
        &Config::default(),
        LANES,
        1,
    )
    .expect("crosscheck")
}

fn scale_metric(m: &mut Metrics, k: usize, factor: f64) {
    let mut a = m.to_array();
    a[k] *= factor;
    *m = Metrics::from_array(a);
}

#[test]
fn the_reference_against_itself_passes_with_no_allowance() {
    let report = check(&mut CpuBackend::new());
    assert!(report.verdict.pass, "{}", report.table());
    assert_eq!(report.lanes, LANES);
    for (name, d) in &report.verdict.metrics {
        assert_eq!(d.max_rel, 0.0, "{name}");
        assert_eq!((d.allowance_lanes, d.failed_lanes), (0, 0), "{name}");
    }
}

#[test]
fn one_metric_of_one_lane_off_by_3e_3_fails() {
    // body_acc_rms of lane 5: its own sensitivity allowance is far below
    // the injected error (checked), so only the fault can decide.
    let k = 0;
    let lane = 5;
    let batches = crosscheck_batches(&Config::default(), LANES, 1);
    let (cfg, batch) = &batches[0];
    let mut cpu = CpuBackend::new();
    let r = cpu.evaluate(cfg, batch).unwrap();
    let sens = sensitivities(&mut cpu, cfg, batch, &r).unwrap();
    assert!(
        SENSITIVITY_FACTOR * sens[lane][k] < 1e-3,
        "lane {lane} is too sensitive for this test: {}",
        sens[lane][k]
    );
    let mut f = faulty(|i, r: &mut LaneResult| {
        if i == lane {
            scale_metric(&mut r.metrics, k, 1.0 + 3e-3);
        }
    });
    let report = check(&mut f);
    assert!(!report.verdict.pass, "{}", report.table());
    let (name, d) = &report.verdict.metrics[k];
    assert_eq!(name, METRIC_NAMES[k].0);
    assert_eq!(d.failed_lanes, 1, "{}", report.table());
    assert_eq!(d.worst_lane, lane);
    assert!((d.max_rel - 3e-3).abs() < 1e-12, "{}", d.max_rel);
    for (other, d) in report.verdict.metrics.iter().filter(|(n, _)| n != name) {
        assert_eq!(d.failed_lanes, 0, "{other}");
    }
}

#[test]
fn a_nan_lane_fails() {
    let mut f = faulty(|i, r: &mut LaneResult| {
        if i == 17 {
            r.metrics = Metrics::nan();
        }
    });
    let report = check(&mut f);
    assert!(!report.verdict.pass, "{}", report.table());
    for (name, d) in &report.verdict.metrics {
        assert_eq!(
            d.failed_lanes, 1,
            "{name}: a NaN where the reference is finite fails"
        );
        assert!(
            d.max_rel.is_infinite() && d.worst_lane == 17,
            "{name}: {d:?}"
        );
    }
    // One infinite metric alone fails too.
    let mut f = faulty(|i, r: &mut LaneResult| {
        if i == 3 {
            let mut a = r.metrics.to_array();
            a[METRIC_COUNT - 2] = f64::INFINITY;
            r.metrics = Metrics::from_array(a);
        }
    });
    assert!(!check(&mut f).verdict.pass);
}

#[test]
fn noise_below_the_tolerance_passes() {
    // Every metric of every lane moved by up to 0.3 of its tolerance, in a
    // pattern that changes from lane to lane and metric to metric.
    let mut f = faulty(|i, r: &mut LaneResult| {
        let mut a = r.metrics.to_array();
        for (k, v) in a.iter_mut().enumerate() {
            let u = ((i * 7 + k * 13) % 11) as f64 / 10.0 - 0.5; // in [−0.5, 0.5]
            *v *= 1.0 + 0.6 * u * tolerance_of(METRIC_NAMES[k].0);
        }
        r.metrics = Metrics::from_array(a);
    });
    let report = check(&mut f);
    assert!(report.verdict.pass, "{}", report.table());
    for (name, d) in &report.verdict.metrics {
        assert!(d.max_rel > 0.0 && d.worst_ratio <= 0.31, "{name}: {d:?}");
    }
}

#[test]
fn a_lane_that_diverges_on_one_side_only_fails() {
    let mut f = faulty(|i, r: &mut LaneResult| {
        if i == 9 {
            r.diverged = true;
            r.diverged_at_s = Some(1.0);
            r.metrics = Metrics::nan();
        }
    });
    let report = check(&mut f);
    assert!(!report.verdict.pass);
    assert_eq!(report.verdict.divergence_mismatches, 1);
}

/// Every RMS metric within 1e-4 relative and every peak within 1e-3 when
/// the initial speed, or both brake torques, change by 1e-7 relative: on
/// the first 48 lanes of each manoeuvre of the crosscheck's sample (seed 1;
/// `cargo run --release --example continuity` measures all 512), on the
/// defaults and on configs/liu2023.toml. The final speed is not bounded
/// here (a car that stops ends at about 1e-50 m/s); the crosscheck judges it
/// against 1 % of the initial speed.
#[test]
fn every_metric_is_continuous_in_the_speed_and_the_brake_torque() {
    let liu = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/liu2023.toml");
    let configs = [
        ("defaults", Config::default()),
        ("liu2023", Config::from_toml_file(&liu).expect("liu2023")),
    ];
    let mut cpu = CpuBackend::new();
    let mut worst = [0.0f64; METRIC_COUNT];
    for (label, base) in &configs {
        for (cfg, batch) in crosscheck_batches(base, 96, 1) {
            let r = cpu.evaluate(&cfg, &batch).expect("reference");
            assert!(r.iter().all(|x| !x.diverged), "{label}: a lane diverged");
            let sens = sensitivities(&mut cpu, &cfg, &batch, &r).expect("probes");
            for (i, s) in sens.iter().enumerate() {
                for (k, (name, _)) in METRIC_NAMES.iter().enumerate() {
                    let Some(bound) = continuity_bound(name) else {
                        continue;
                    };
                    assert!(
                        s[k] <= bound,
                        "{label} {} lane {i} ({}): {name} moves by {:.3e} (bound {bound:.0e})",
                        cfg.maneuver.kind.name(),
                        batch[i].topology.name,
                        s[k]
                    );
                    worst[k] = worst[k].max(s[k]);
                }
            }
        }
    }
    eprintln!("worst sensitivities: {worst:?}");
}

/// The case that used to jump by 6 %: L2 with b = 100 kg on the default
/// step-steer-brake, at 20 and 20.00001 m/s.
#[test]
fn the_l2_pair_agrees_to_1e_4() {
    let mut cfg = Config::default();
    cfg.suspension.set("bf", 100.0).unwrap();
    cfg.suspension.set("br", 100.0).unwrap();
    let lane = vec![Lane {
        topology: std::sync::Arc::new(isdlab::model::network::preset("L2").unwrap()),
        params: cfg.suspension,
        road_seed: cfg.road.seed,
    }];
    let mut cpu = CpuBackend::new();
    let a = cpu.evaluate(&cfg, &lane).unwrap()[0].metrics.to_array();
    cfg.maneuver.speed = 20.00001;
    let b = cpu.evaluate(&cfg, &lane).unwrap()[0].metrics.to_array();
    for (k, (name, _)) in METRIC_NAMES.iter().enumerate().take(METRIC_COUNT - 1) {
        let rel = (a[k] - b[k]).abs() / a[k].abs();
        assert!(rel <= 1e-4, "{name}: {} vs {} ({rel:.2e})", a[k], b[k]);
    }
}
