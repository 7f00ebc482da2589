//! NSGA-II on the standard benchmarks, determinism and resume, and the
//! suspension problem.

use std::sync::Arc;

use isdlab::config::Config;
use isdlab::engine::CpuBackend;
use isdlab::model::network::preset;
use isdlab::opt::hypervolume::hypervolume;
use isdlab::opt::nsga2::{pareto_set, Nsga2, Settings};
use isdlab::opt::problems::{igd, zdt1_front, Benchmark};
use isdlab::opt::Problem;
use isdlab::studies::optimize::SuspensionProblem;

fn run(problem: Benchmark, pop: usize, gens: usize, seed: u64) -> Nsga2 {
    let mut p = problem;
    let settings = Settings {
        pop_size: pop,
        generations: gens,
        seed,
        ..Settings::default()
    };
    let mut n = Nsga2::start(&mut p, settings, problem.reference_point()).expect("start");
    while !n.finished() {
        n.step(&mut p).expect("step");
    }
    n
}

fn front(n: &Nsga2) -> Vec<Vec<f64>> {
    pareto_set(&n.state.population)
        .iter()
        .map(|i| i.f.clone())
        .collect()
}

#[test]
fn zdt1_converges_to_the_analytical_front() {
    // 100 × 250 = 25 000 evaluations, as the reference budget.
    let n = run(Benchmark::Zdt1, 100, 250, 1);
    assert_eq!(n.state.evaluations, 25_000);
    let d = igd(&zdt1_front(1000), &front(&n));
    eprintln!("ZDT1 IGD after 25 000 evaluations: {d:.5}");
    assert!(d < 0.01, "IGD {d}");
    let hv = hypervolume(&front(&n), &[1.1, 1.1]).unwrap();
    // The true front's hypervolume is 1.1² − 1/3·… ≈ 0.8716.
    assert!(hv > 0.866 && hv < 0.8717, "hypervolume {hv}");
}

#[test]
fn every_reported_point_of_a_constrained_problem_is_feasible() {
    for (problem, min_hv) in [
        (Benchmark::Bnh, 5900.0),
        (Benchmark::Tnk, 0.42),
        (Benchmark::Osy, 15_000.0),
    ] {
        let n = run(problem, 100, 100, 3);
        let set = pareto_set(&n.state.population);
        assert!(set.len() >= 20, "{}: {} points", problem.name(), set.len());
        for p in &set {
            assert!(
                p.cv <= 0.0 && p.g.iter().all(|g| *g <= 0.0),
                "{}: infeasible point {:?}",
                problem.name(),
                p.g
            );
            let (xl, xu) = problem.bounds();
            assert!(p
                .x
                .iter()
                .zip(xl.iter().zip(&xu))
                .all(|(x, (l, u))| x >= l && x <= u));
        }
        let hv = hypervolume(&front(&n), &problem.reference_point()).unwrap();
        eprintln!(
            "{}: hypervolume {hv:.4} after 10 000 evaluations",
            problem.name()
        );
        assert!(hv > min_hv, "{}: hypervolume {hv}", problem.name());
    }
}

#[test]
fn dtlz2_spreads_over_the_sphere() {
    let n = run(Benchmark::Dtlz2, 100, 150, 2);
    for p in front(&n) {
        let r = p.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((r - 1.0).abs() < 0.1, "point off the unit sphere: r = {r}");
    }
    let hv = hypervolume(&front(&n), &[1.1, 1.1, 1.1]).unwrap();
    // The sphere octant's hypervolume against 1.1³ is 1.331 − π/6 ≈ 0.8074.
    assert!(hv > 0.65 && hv < 0.8074, "hypervolume {hv}");
}

#[test]
fn the_same_seed_gives_bit_identical_results_and_another_seed_does_not() {
    let a = run(Benchmark::Zdt3, 40, 30, 9);
    let b = run(Benchmark::Zdt3, 40, 30, 9);
    let c = run(Benchmark::Zdt3, 40, 30, 10);
    assert_eq!(a.state.population, b.state.population);
    assert_ne!(a.state.population, c.state.population);
}

#[test]
fn a_resumed_run_ends_exactly_where_an_uninterrupted_one_does() {
    let whole = run(Benchmark::Osy, 40, 20, 5);
    let mut p = Benchmark::Osy;
    let reference = p.reference_point();
    let mut half = Nsga2::start(
        &mut p,
        Settings {
            pop_size: 40,
            generations: 8,
            seed: 5,
            ..Settings::default()
        },
        reference,
    )
    .unwrap();
    while !half.finished() {
        half.step(&mut p).unwrap();
    }
    // Through the checkpoint's JSON, as --resume reads it.
    let text = serde_json::to_string(&half.state).unwrap();
    let mut state: isdlab::opt::nsga2::RunState = serde_json::from_str(&text).unwrap();
    state.settings.generations = 20;
    let mut resumed = Nsga2::resume(state).unwrap();
    while !resumed.finished() {
        resumed.step(&mut p).unwrap();
    }
    assert_eq!(resumed.state.population, whole.state.population);
    assert_eq!(resumed.state.history, whole.state.history);
}

#[test]
fn bad_settings_are_errors_naming_the_setting() {
    let mut p = Benchmark::Zdt1;
    for (s, needle) in [
        (
            Settings {
                pop_size: 3,
                ..Settings::default()
            },
            "--pop",
        ),
        (
            Settings {
                generations: 0,
                ..Settings::default()
            },
            "--gens",
        ),
        (
            Settings {
                sbx_prob: 1.5,
                ..Settings::default()
            },
            "sbx_prob",
        ),
    ] {
        let e = Nsga2::start(&mut p, s, vec![1.1, 1.1])
            .err()
            .expect("must fail");
        assert!(e.to_string().contains(needle), "{e}");
    }
    assert!(Benchmark::from_name("zdt9")
        .unwrap_err()
        .to_string()
        .contains("zdt9"));
}

#[test]
fn the_suspension_problem_keeps_only_points_better_than_passive() {
    let mut cfg = Config::default();
    cfg.maneuver.duration_s = Some(2.0);
    let mut cpu = CpuBackend::new();
    let topo = Arc::new(preset("L6").unwrap());
    let mut problem = SuspensionProblem::new(cfg, topo, 1, &mut cpu).expect("problem");
    // L6 (K | b - c) has no auxiliary spring: only c and b are optimised.
    assert_eq!(problem.var_names(), vec!["cf", "cr", "bf", "br"]);
    let passive = problem.passive;
    let settings = Settings {
        pop_size: 12,
        generations: 3,
        seed: 4,
        ..Settings::default()
    };
    let reference = problem.reference_point();
    let mut n = Nsga2::start(&mut problem, settings, reference).unwrap();
    while !n.finished() {
        n.step(&mut problem).unwrap();
    }
    assert_eq!(n.state.evaluations, 36);
    for p in pareto_set(&n.state.population) {
        assert!(
            p.f[0] < passive.body_acc_rms
                && p.f[1] < passive.roll_acc_rms
                && p.f[2] < passive.pitch_acc_rms
        );
        assert!(p.extra[3] <= passive.dtl_rms && p.extra[4] <= passive.sws_rms);
        assert_eq!(p.extra.len(), 5);
    }
    // The passive values themselves sit on the boundary, so the
    // hypervolume of any feasible set against them is ≥ 0.
    assert!(n
        .state
        .history
        .iter()
        .all(|h| h.hypervolume.unwrap() >= 0.0));
}

#[test]
fn robust_design_optimises_the_means_over_realisations_and_reports_their_spread() {
    use isdlab::engine::{BatchEvaluator, Lane};
    use isdlab::studies::montecarlo::MonteCarlo;
    let mut cfg = Config::default();
    cfg.maneuver.duration_s = Some(1.0);
    let topology = Arc::new(preset("L6").expect("L6"));
    let mut backend = CpuBackend::new();
    let mc = MonteCarlo {
        roads: 3,
        road_seed_base: 7,
        perturb: Vec::new(),
        perturb_seed: 1,
    };
    let mut problem = SuspensionProblem::new(cfg.clone(), topology.clone(), 7, &mut backend)
        .expect("problem")
        .with_monte_carlo(mc)
        .expect("robust");
    assert_eq!(
        problem.extra_names().len(),
        10,
        "{:?}",
        problem.extra_names()
    );
    assert!(problem
        .extra_names()
        .contains(&"body_acc_rms_sd".to_string()));
    let x = vec![1500.0, 1300.0, 400.0, 300.0];
    assert_eq!(problem.var_names(), ["cf", "cr", "bf", "br"]);
    let e = problem
        .evaluate(std::slice::from_ref(&x))
        .expect("evaluate");
    let passive_mean = problem.passive;
    drop(problem);
    // The same point on the three roads, one at a time.
    let mut p = cfg.suspension;
    for (n, v) in ["cf", "cr", "bf", "br"].iter().zip(&x) {
        p.set(n, *v).unwrap();
    }
    let lanes: Vec<Lane> = (7..10)
        .map(|s| Lane {
            topology: topology.clone(),
            params: p,
            road_seed: s,
        })
        .collect();
    let runs = CpuBackend::new().evaluate(&cfg, &lanes).expect("runs");
    let ba: Vec<f64> = runs.iter().map(|r| r.metrics.body_acc_rms).collect();
    let mean = ba.iter().sum::<f64>() / 3.0;
    let sd = (ba.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 2.0).sqrt();
    assert!(
        (e[0].f[0] - mean).abs() <= 1e-12 * mean,
        "objective {} vs mean {mean}",
        e[0].f[0]
    );
    assert!(
        (e[0].extra[5] - sd).abs() <= 1e-9 * sd,
        "spread {} vs {sd}",
        e[0].extra[5]
    );
    // The constraint compares the mean with the passive mean.
    let g0 = (mean - passive_mean.body_acc_rms) / passive_mean.body_acc_rms + 1e-9;
    assert!((e[0].g[0] - g0).abs() <= 1e-12, "{} vs {g0}", e[0].g[0]);
}
