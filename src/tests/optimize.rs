//! NSGA-II on the standard benchmarks, determinism and resume, and the
//! suspension problem.

use std::sync::Arc;

use crate::config::Config;
use crate::engine::CpuBackend;
use crate::model::network::preset;
use crate::opt::hypervolume::hypervolume;
use crate::opt::nsga2::{pareto_set, Nsga2, Settings};
use crate::opt::problems::{igd, zdt1_front, Benchmark};
use crate::opt::Problem;
use crate::studies::optimize::SuspensionProblem;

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

/// Non-dominated subset (minimisation) of a sampled front.
fn non_dominated(points: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
    let dominates = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x <= y) && a != b;
    points
        .iter()
        .filter(|p| !points.iter().any(|q| dominates(q, p)))
        .cloned()
        .collect()
}

/// The analytic Pareto front of a constrained benchmark, sampled at `n`
/// points per piece of its known Pareto-optimal set (Deb, "Multi-Objective
/// Optimization using Evolutionary Algorithms", 2001; the sets pymoo's
/// `pareto_front()` evaluates), through the problem's own objectives:
/// * BNH: x1 = x2 ∈ [0, 3], and x1 ∈ [3, 5] with x2 = 3;
/// * TNK: the boundary r(θ)² = 1 + 0.1 cos 16θ of its first constraint
///   (x = r cos θ, y = r sin θ) where the second holds, non-dominated;
/// * OSY: its five pieces AB, BC, CD, DE, EF.
fn analytic_front(problem: Benchmark, n: usize) -> Vec<Vec<f64>> {
    let lin = |a: f64, b: f64| (0..n).map(move |i| a + (b - a) * i as f64 / (n - 1) as f64);
    let xs: Vec<Vec<f64>> = match problem {
        Benchmark::Bnh => lin(0.0, 3.0)
            .map(|x| vec![x, x])
            .chain(lin(3.0, 5.0).map(|x| vec![x, 3.0]))
            .collect(),
        Benchmark::Tnk => lin(1e-6, std::f64::consts::FRAC_PI_2 - 1e-6)
            .map(|t| {
                let r = (1.0 + 0.1 * (16.0 * t).cos()).sqrt();
                vec![r * t.cos(), r * t.sin()]
            })
            .filter(|x| (x[0] - 0.5).powi(2) + (x[1] - 0.5).powi(2) <= 0.5)
            .collect(),
        Benchmark::Osy => lin(1.0, 5.0)
            .flat_map(|x3| {
                [
                    vec![5.0, 1.0, x3, 0.0, 5.0, 0.0],
                    vec![5.0, 1.0, x3, 0.0, 1.0, 0.0],
                ]
            })
            .chain(lin(4.056, 5.0).map(|x1| vec![x1, (x1 - 2.0) / 3.0, 1.0, 0.0, 1.0, 0.0]))
            .chain(lin(1.0, 3.732).map(|x3| vec![0.0, 2.0, x3, 0.0, 1.0, 0.0]))
            .chain(lin(0.0, 1.0).map(|x1| vec![x1, 2.0 - x1, 1.0, 0.0, 1.0, 0.0]))
            .collect(),
        _ => unreachable!("analytic fronts of the constrained benchmarks only"),
    };
    // The Pareto-optimal sets are feasible (to rounding at their edges).
    for x in &xs {
        let e = problem.eval(x);
        assert!(
            e.g.iter().all(|g| *g <= 1e-9),
            "{}: {x:?} infeasible: {:?}",
            problem.name(),
            e.g
        );
    }
    non_dominated(xs.iter().map(|x| problem.eval(x).f).collect())
}

#[test]
fn the_sampled_analytic_fronts_are_fine_enough_to_bound_with() {
    // Doubling the sampling changes each front's hypervolume by under
    // 1e-3: the sampled value is the continuous front's to that precision.
    for problem in [Benchmark::Bnh, Benchmark::Tnk, Benchmark::Osy] {
        let reference = problem.reference_point();
        let coarse = hypervolume(&analytic_front(problem, 1000), &reference).unwrap();
        let fine = hypervolume(&analytic_front(problem, 2000), &reference).unwrap();
        assert!(
            (fine - coarse).abs() <= 1e-3 * fine,
            "{}: {coarse} vs {fine}",
            problem.name()
        );
    }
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
    // Upper bound, analytic: the front f2 = 1 − √f1, f1 ∈ [0, 1], dominates
    // 1.1² − ∫₀¹ (1 − √f1) df1 = 1.21 − 1/3 of the box up to (1.1, 1.1); no
    // finite set exceeds it.
    let analytic = 1.21 - 1.0 / 3.0;
    // Lower bound: 100 points of the analytic front evenly spaced in f1 (as
    // many as the population), less 0.5 %.
    let even = hypervolume(&zdt1_front(100), &[1.1, 1.1]).unwrap();
    eprintln!("ZDT1 hypervolume {hv:.5}: analytic {analytic:.5}, 100 even points {even:.5}");
    assert!(hv <= analytic && hv >= 0.995 * even, "hypervolume {hv}");
}

#[test]
fn every_reported_point_of_a_constrained_problem_is_feasible() {
    // Least share of the analytic front's hypervolume a converged 100-point
    // run reaches (measured: BNH 99.4 %, TNK 98.7 %, OSY 97.9 %).
    for (problem, floor) in [
        (Benchmark::Bnh, 0.98),
        (Benchmark::Tnk, 0.97),
        (Benchmark::Osy, 0.95),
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
        // Bounds from the analytic front (see analytic_front; its sampled
        // hypervolume is the continuous front's to 1e-3): no feasible set
        // exceeds it (1e-3 for the sampling), and the run reaches `floor`
        // of it.
        let analytic =
            hypervolume(&analytic_front(problem, 2000), &problem.reference_point()).unwrap();
        eprintln!(
            "{}: hypervolume {hv:.4} after 10 000 evaluations, analytic front {analytic:.4} ({:.2} %)",
            problem.name(),
            100.0 * hv / analytic
        );
        assert!(
            hv <= analytic * (1.0 + 1e-3) && hv >= floor * analytic,
            "{}: hypervolume {hv} vs analytic {analytic}",
            problem.name()
        );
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
    // Upper bound, analytic: the octant of the unit sphere dominates
    // 1.1³ − π/6 of the box up to (1.1, 1.1, 1.1).
    let analytic = 1.331 - std::f64::consts::PI / 6.0;
    // Lower bound: the 91 points of the true front on the simplex lattice
    // with 12 divisions (Das & Dennis; pymoo's reference directions for
    // DTLZ2) projected onto the sphere, less 10 %: NSGA-II's crowding
    // distance spreads three objectives less evenly than a lattice (the
    // reason NSGA-III exists; measured here 94 % of the lattice's value).
    let mut lattice = Vec::new();
    for i in 0..=12 {
        for j in 0..=12 - i {
            let w = [i as f64, j as f64, (12 - i - j) as f64];
            let norm = w.iter().map(|v| v * v).sum::<f64>().sqrt();
            lattice.push(w.iter().map(|v| v / norm).collect::<Vec<f64>>());
        }
    }
    let even = hypervolume(&lattice, &[1.1, 1.1, 1.1]).unwrap();
    eprintln!("DTLZ2 hypervolume {hv:.4}: analytic {analytic:.4}, 91 lattice points {even:.4}");
    assert!(hv <= analytic && hv >= 0.90 * even, "hypervolume {hv}");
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
    let mut state: crate::opt::nsga2::RunState = serde_json::from_str(&text).unwrap();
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
        pop_size: 40,
        generations: 12,
        seed: 1,
        ..Settings::default()
    };
    let reference = problem.reference_point();
    let mut n = Nsga2::start(&mut problem, settings, reference).unwrap();
    while !n.finished() {
        n.step(&mut problem).unwrap();
    }
    assert_eq!(n.state.evaluations, 480);
    // Not vacuous: 29 of the 40 are feasible and better than passive
    // (measured).
    let set = pareto_set(&n.state.population);
    assert!(set.len() >= 10, "{} feasible points", set.len());
    for p in set {
        assert!(
            p.f[0] < passive.body_acc_rms
                && p.f[1] < passive.roll_acc_rms
                && p.f[2] < passive.pitch_acc_rms
        );
        assert!(p.extra[3] <= passive.dtl_rms && p.extra[4] <= passive.sws_rms);
        assert_eq!(p.extra.len(), 5);
    }
    // The hypervolume against the passive values: 0 until a feasible point
    // is found (generation 6 here), then it never falls, since the
    // feasible front (29 points) never fills the population of 40 and
    // elitist selection keeps it whole; it ends at 1.34e-7 (measured),
    // and the test holds it to at least half that.
    let hv: Vec<f64> = n
        .state
        .history
        .iter()
        .map(|h| h.hypervolume.unwrap())
        .collect();
    assert!(hv.windows(2).all(|w| w[1] >= w[0]), "{hv:?}");
    assert!(hv[0] == 0.0 && *hv.last().unwrap() >= 0.67e-7, "{hv:?}");
}

#[test]
fn robust_design_optimises_the_means_over_realisations_and_reports_their_spread() {
    use crate::engine::{BatchEvaluator, Lane};
    use crate::studies::montecarlo::MonteCarlo;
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
