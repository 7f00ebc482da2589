//! The crosscheck's verdict and the continuity it relies on, on the CPU
//! alone: deliberately wrong evaluators must fail it, an evaluator within
//! the tolerance or within the f32 roundoff ensemble's own spread must
//! pass, no threshold is ever infinite or NaN, and every metric of the
//! reference changes smoothly with the initial speed and the brake torques.

use crate::config::Config;
use crate::engine::gpu::AdapterSummary;
use crate::engine::metrics::{Metrics, METRIC_COUNT, METRIC_NAMES};
use crate::engine::{BatchEvaluator, CpuBackend, EngineError, Lane, LaneResult};
use crate::model::road::RoadClass;
use crate::studies::crosscheck::{
    crosscheck_batches, ensemble_spread, judge, roundoff_stream, run_crosscheck, sensitivities,
    threshold_of, tolerance_of, CrosscheckOptions, LaneSpread, ENSEMBLE, SPREAD_FACTOR,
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

fn check_on(
    candidate: &mut dyn BatchEvaluator,
    base: &Config,
    lanes: usize,
) -> crate::studies::crosscheck::CrosscheckReport {
    let opts = CrosscheckOptions {
        probes: false,
        ..CrosscheckOptions::new(lanes, 1)
    };
    let report = run_crosscheck(
        candidate,
        AdapterSummary::without_adapter("test evaluator"),
        base,
        opts,
    )
    .expect("crosscheck");
    assert_eq!(report.ensemble, ENSEMBLE);
    report
}

fn check(candidate: &mut dyn BatchEvaluator) -> crate::studies::crosscheck::CrosscheckReport {
    check_on(candidate, &Config::default(), LANES)
}

/// The defaults on an ISO class F road: rough enough that wheels leave the
/// road and roundoff moves some lanes' metrics beyond the tolerance.
fn rough() -> Config {
    let mut cfg = Config::default();
    cfg.road.class = Some(RoadClass::F);
    cfg
}

/// Each lane's ensemble spread in the first batch of a crosscheck of
/// `lanes` lanes on `base` (seed 1), as the crosscheck computes it.
fn first_batch_spreads(base: &Config, lanes: usize) -> Vec<LaneSpread> {
    let batches = crosscheck_batches(base, lanes, 1);
    let (cfg, batch) = &batches[0];
    let mut cpu = CpuBackend::new();
    let r = cpu.evaluate(cfg, batch).unwrap();
    let members = cpu
        .evaluate_roundoff(cfg, batch, ENSEMBLE, roundoff_stream(1, 0))
        .unwrap();
    ensemble_spread(&r, &members, cfg.maneuver.speed)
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

/// A synthetic reference of [`LANES`] lanes (metric k of lane i:
/// 0.1 (1 + i/8) (1 + k/4), the final speed 18 + i/100 m/s) and spreads of
/// zero: the verdict's logic on arrays, without a simulation.
fn synthetic() -> (Vec<LaneResult>, Vec<LaneSpread>) {
    let reference = (0..LANES)
        .map(|i| {
            let mut a: [f64; METRIC_COUNT] =
                std::array::from_fn(|k| 0.1 * (1.0 + i as f64 / 8.0) * (1.0 + k as f64 / 4.0));
            a[METRIC_COUNT - 1] = 18.0 + i as f64 / 100.0;
            LaneResult {
                metrics: Metrics::from_array(a),
                diverged: false,
                diverged_at_s: None,
            }
        })
        .collect();
    let spreads = (0..LANES)
        .map(|_| LaneSpread {
            spread: [0.0; METRIC_COUNT],
            diverged: 0,
            members: ENSEMBLE,
        })
        .collect();
    (reference, spreads)
}

/// The verdict on the synthetic reference with `fault` applied to lane i
/// of a copy.
fn synthetic_verdict(
    mut fault: impl FnMut(usize, &mut LaneResult),
) -> crate::studies::crosscheck::Verdict {
    let (reference, spreads) = synthetic();
    let mut candidate = reference.clone();
    for (i, r) in candidate.iter_mut().enumerate() {
        fault(i, r);
    }
    judge(&reference, &spreads, None, &candidate, 20.0)
}

#[test]
fn one_metric_of_one_lane_off_by_3e_3_fails() {
    let (k, lane) = (0, 5);
    let v = synthetic_verdict(|i, r: &mut LaneResult| {
        if i == lane {
            scale_metric(&mut r.metrics, k, 1.0 + 3e-3);
        }
    });
    assert!(!v.pass);
    let (name, d) = &v.metrics[k];
    assert_eq!(name, METRIC_NAMES[k].0);
    assert_eq!(d.failed_lanes, 1, "{d:?}");
    assert_eq!(d.worst_lane, lane);
    assert!((d.max_rel - 3e-3).abs() < 1e-12, "{}", d.max_rel);
    for (other, d) in v.metrics.iter().filter(|(n, _)| n != name) {
        assert_eq!(d.failed_lanes, 0, "{other}");
    }
}

#[test]
fn a_nan_lane_fails() {
    let v = synthetic_verdict(|i, r: &mut LaneResult| {
        if i == 17 {
            r.metrics = Metrics::nan();
        }
    });
    assert!(!v.pass);
    for (name, d) in &v.metrics {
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
    let v = synthetic_verdict(|i, r: &mut LaneResult| {
        if i == 3 {
            let mut a = r.metrics.to_array();
            a[METRIC_COUNT - 2] = f64::INFINITY;
            r.metrics = Metrics::from_array(a);
        }
    });
    assert!(!v.pass);
    assert_eq!(v.metrics[METRIC_COUNT - 2].1.failed_lanes, 1);
}

#[test]
fn noise_below_the_tolerance_passes() {
    // Every metric of every lane moved by up to 0.3 of its tolerance, in a
    // pattern that changes from lane to lane and metric to metric.
    let v = synthetic_verdict(|i, r: &mut LaneResult| {
        let mut a = r.metrics.to_array();
        for (k, v) in a.iter_mut().enumerate() {
            let u = ((i * 7 + k * 13) % 11) as f64 / 10.0 - 0.5; // in [−0.5, 0.5]
            *v *= 1.0 + 0.6 * u * tolerance_of(METRIC_NAMES[k].0);
        }
        r.metrics = Metrics::from_array(a);
    });
    assert!(v.pass, "{v:?}");
    for (name, d) in &v.metrics {
        assert!(d.max_rel > 0.0 && d.worst_ratio <= 0.31, "{name}: {d:?}");
    }
}

#[test]
fn a_lane_that_diverges_on_one_side_only_fails() {
    let v = synthetic_verdict(|i, r: &mut LaneResult| {
        if i == 9 {
            r.diverged = true;
            r.diverged_at_s = Some(1.0);
            r.metrics = Metrics::nan();
        }
    });
    assert!(!v.pass);
    assert_eq!(v.divergence_mismatches, 1);
}

/// The CPU reference rounding as f32 from streams of its own: one more
/// member of the ensemble, i.e. noise of the ensemble's own size. On a
/// class F road, where the spread sets some lanes' thresholds, it passes.
struct OneMoreMember {
    cpu: CpuBackend,
    stream: u64,
}

impl BatchEvaluator for OneMoreMember {
    fn backend_name(&self) -> &'static str {
        "one more member"
    }

    fn evaluate(&mut self, cfg: &Config, lanes: &[Lane]) -> Result<Vec<LaneResult>, EngineError> {
        self.stream += 1;
        let runs = self
            .cpu
            .evaluate_roundoff(cfg, lanes, 1, 1_000_000 + self.stream)?;
        Ok(runs.into_iter().map(|mut r| r.remove(0)).collect())
    }
}

#[test]
fn noise_of_the_ensembles_own_size_passes_where_the_spread_sets_the_threshold() {
    let mut member = OneMoreMember {
        cpu: CpuBackend::new(),
        stream: 0,
    };
    let report = check_on(&mut member, &rough(), 64);
    assert!(report.verdict.pass, "{}", report.table());
    assert!(
        report.verdict.spread_lanes > 0,
        "no lane's threshold was set by its spread: {}",
        report.table()
    );
    for (name, d) in &report.verdict.metrics {
        assert!(d.max_rel > 0.0 || d.spread == 0.0, "{name}: {d:?}");
        assert!(d.worst_ratio <= 1.0, "{name}: {d:?}");
    }
}

#[test]
fn one_hundred_times_the_spread_on_one_lane_fails() {
    // The lane and metric of the first batch whose spread is largest
    // against its tolerance, on a class F road: its threshold is
    // C · spread (checked), and 100 times the spread exceeds it.
    let base = rough();
    let lanes = 64;
    let spreads = first_batch_spreads(&base, lanes);
    let (mut lane, mut k, mut best) = (0, 0, 0.0);
    for (i, s) in spreads.iter().enumerate() {
        for (j, (name, _)) in METRIC_NAMES.iter().enumerate() {
            let r = s.spread[j] / tolerance_of(name);
            if s.diverged == 0 && r.is_finite() && r > best {
                (lane, k, best) = (i, j, r);
            }
        }
    }
    let spread = spreads[lane].spread[k];
    assert!(
        SPREAD_FACTOR * spread > tolerance_of(METRIC_NAMES[k].0),
        "no lane's spread sets its threshold: the largest is {spread:.3e} ({})",
        METRIC_NAMES[k].0
    );
    let mut f = faulty(|i, r: &mut LaneResult| {
        if i == lane {
            scale_metric(&mut r.metrics, k, 1.0 + 100.0 * spread);
        }
    });
    let report = check_on(&mut f, &base, lanes);
    assert!(!report.verdict.pass, "{}", report.table());
    let d = &report.verdict.metrics[k].1;
    assert_eq!(d.failed_lanes, 1, "{}", report.table());
    assert_eq!(d.worst_lane, lane);
    assert!(
        (d.worst_ratio - 100.0 / SPREAD_FACTOR).abs() < 0.01 * 100.0 / SPREAD_FACTOR,
        "{d:?}"
    );
    for (j, (other, d)) in report.verdict.metrics.iter().enumerate() {
        if j != k {
            assert_eq!(d.failed_lanes, 0, "{other}");
        }
    }
}

fn result(values: f64, diverged: bool) -> LaneResult {
    LaneResult {
        metrics: if diverged {
            Metrics::nan()
        } else {
            Metrics::from_array([values; METRIC_COUNT])
        },
        diverged,
        diverged_at_s: diverged.then_some(1.0),
    }
}

#[test]
fn no_threshold_is_ever_infinite_or_nan() {
    assert_eq!(threshold_of(1e-3, f64::INFINITY), None);
    assert_eq!(threshold_of(1e-3, f64::NAN), None);
    assert_eq!(threshold_of(1e-3, -1.0), None);
    assert_eq!(threshold_of(1e-3, 0.0), Some(1e-3));
    assert_eq!(threshold_of(1e-3, 1e-4), Some(SPREAD_FACTOR * 1e-4));
    // Lanes: 0 ordinary; 1 an ensemble member's metrics NaN (not
    // diverged); 2 one member diverged, the reference not; 3 reference,
    // members and candidate all diverged; 4 a member off by 10 %; 5 the
    // reference diverged and one member not.
    let u0 = 20.0;
    let reference: Vec<LaneResult> = [
        (1.0, false),
        (1.0, false),
        (1.0, false),
        (0.0, true),
        (1.0, false),
        (0.0, true),
    ]
    .iter()
    .map(|&(v, d)| result(v, d))
    .collect();
    let members: Vec<Vec<LaneResult>> = vec![
        vec![result(1.0 + 1e-7, false); ENSEMBLE],
        [
            vec![result(f64::NAN, false)],
            vec![result(1.0, false); ENSEMBLE - 1],
        ]
        .concat(),
        [
            vec![result(0.0, true)],
            vec![result(1.0, false); ENSEMBLE - 1],
        ]
        .concat(),
        vec![result(0.0, true); ENSEMBLE],
        [
            vec![result(1.1, false)],
            vec![result(1.0, false); ENSEMBLE - 1],
        ]
        .concat(),
        [
            vec![result(1.0, false)],
            vec![result(0.0, true); ENSEMBLE - 1],
        ]
        .concat(),
    ];
    let spread = ensemble_spread(&reference, &members, u0);
    assert!(spread[1].spread.iter().all(|s| !s.is_finite()));
    assert_eq!(spread[2].diverged, 1);
    assert!((spread[4].spread[0] - 0.1).abs() < 1e-12);
    let mut candidate = reference.clone();
    candidate[4] = result(1.05, false);
    let v = judge(&reference, &spread, None, &candidate, u0);
    for (name, d) in &v.metrics {
        assert!(
            d.max_threshold.is_finite() && d.max_threshold >= d.tolerance,
            "{name}: {d:?}"
        );
        assert!(d.spread.is_finite(), "{name}: {d:?}");
        assert!(d.max_sensitivity.is_none());
        // Lane 1 fails (its spread is not finite); lane 4 passes within
        // 20 × 10 %.
        assert_eq!(d.failed_lanes, 1, "{name}: {d:?}");
        // Only lane 4's spread sets its threshold (lane 0's 20 · 1e-7 is
        // below the tolerance).
        assert_eq!(d.spread_lanes, 1, "{name}: {d:?}");
    }
    assert_eq!(v.ensemble_divergences, 2, "lanes 2 and 5");
    assert_eq!(v.diverged_both, 1, "lane 3");
    assert_eq!(v.divergence_mismatches, 0);
    assert!(!v.pass);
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
                    let Some(bound) =
                        crate::engine::metrics::metric(name).and_then(|m| m.continuity)
                    else {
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
        topology: std::sync::Arc::new(crate::model::network::preset("L2").unwrap()),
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
