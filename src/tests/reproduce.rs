//! The reproduction of Liu et al. (2023): the quarter-car and the 14-DOF
//! model judge the paper's Table 3 optimum of L4 alike where both apply,
//! the study's lanes are the ones `simulate` runs, and its statistics
//! (`isdlab reproduce liu2023`'s files and errors: tests/reproduce.rs).

use super::common;

use crate::config::Config;
use crate::engine::{BatchEvaluator, CpuBackend, Lane};
use crate::studies::liu2023::{
    paper, run, Candidate, Liu2023Spec, Paired, Setup, Verdict, LIU2023_TOML,
};

/// L4 with the paper's Table 3 values.
fn l4_table3() -> Candidate {
    Candidate::table3()
        .expect("presets")
        .into_iter()
        .find(|c| c.name() == "L4")
        .expect("L4 in Table 3")
}

#[test]
fn the_quarter_car_and_the_14_dof_model_change_l4_the_same_way_on_a_straight_run() {
    // On a straight run (no steer, no brake) the linear quarter-car of the
    // paper's kind and the 14-DOF model both apply: with the paper's L4
    // optimum each of BA, SWS and DTL must change the same way in both,
    // the 14-DOF change resolved at 95 % over 20 paired roads, and BA the
    // same way at both quarter-car corners (the body centre lies between
    // them). Measured: BA +1.5 %/+34.2 % (front/rear quarter-car) against
    // +16.2 % (14-DOF), SWS −8.7 % against −11.5 %, DTL −2.4 % against
    // −3.2 % on configs/liu2023.toml.
    let spec = Liu2023Spec {
        seeds: 20,
        first_seed: 1,
        candidates: vec![l4_table3()],
    };
    let results = run(&spec, None).expect("study");
    let rows = results.quarter_car();
    assert_eq!(rows.len(), 2 * 3);
    for row in &rows {
        let (name, _, _) = paper::METRICS[row.metric];
        assert!(
            row.models_agree(),
            "{} {name}: quarter-car front {:+.2} %, rear {:+.2} %, 14-DOF straight {:+.2} % {:?}",
            row.setup.name(),
            row.change_pct(true),
            row.change_pct(false),
            row.straight.change_pct(),
            row.straight.change_ci_pct()
        );
    }
    // Both models raise BA where the paper's Table 4 lowers it by 24.7 %.
    for row in rows.iter().filter(|r| r.metric == 0) {
        assert_eq!(row.straight.direction(), 1, "{:?}", row.straight);
        assert!(row.paper_change_pct.is_some_and(|p| p < 0.0));
    }
}

#[test]
fn the_study_runs_the_lanes_simulate_runs() {
    // Passive on seed 1 of the built-in liu2023 set-up is the lane of
    // `isdlab simulate --config configs/liu2023.toml`, bit for bit.
    let spec = Liu2023Spec {
        seeds: 2,
        first_seed: 1,
        candidates: vec![l4_table3()],
    };
    let results = run(&spec, None).expect("study");
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/liu2023.toml");
    let cfg = Config::from_toml_file(&path).expect("configs/liu2023.toml");
    assert_eq!(
        std::fs::read_to_string(&path).expect("readable"),
        LIU2023_TOML
    );
    let lane = Lane {
        topology: common::topology("passive"),
        params: cfg.suspension,
        road_seed: 1,
    };
    let own = CpuBackend::new().evaluate(&cfg, &[lane]).expect("lane")[0];
    let runs = results.runs(Setup::Liu2023).expect("liu2023 ran");
    assert_eq!(runs.step[0][0], own.metrics.to_array());
    // And L4 with its Table 3 values is that config with them set.
    let mut l4 = cfg.clone();
    for (k, v) in paper::OPTIMA[0].values {
        l4.suspension.set(k, *v).expect("Table 3 value");
    }
    let lane = Lane {
        topology: common::topology("L4"),
        params: l4.suspension,
        road_seed: 2,
    };
    let own = CpuBackend::new().evaluate(&l4, &[lane]).expect("lane")[0];
    assert_eq!(runs.step[1][1], own.metrics.to_array());
}

#[test]
fn a_paired_change_is_judged_by_its_interval() {
    // Differences −0.1, −0.2, −0.3 on a passive mean of 2: −10 %, with the
    // 95 % half-width t(2)·sd/√3 = 4.303 · 0.1/√3 of 0.2484 → ±12.42 %.
    let p = Paired::of(&[1.0, 2.0, 3.0], &[0.9, 1.8, 2.7]);
    assert!((p.change_pct() + 10.0).abs() < 1e-9);
    let (lo, hi) = p.change_ci_pct();
    let half = 4.303 * 0.1 / 3f64.sqrt() / 2.0 * 100.0;
    assert!((lo - (-10.0 - half)).abs() < 1e-9 && (hi - (-10.0 + half)).abs() < 1e-9);
    assert_eq!(p.direction(), 0, "the interval holds zero");
    let q = Paired::of(&[1.0, 2.0, 3.0], &[0.9, 1.9, 2.9]);
    assert_eq!(q.direction(), -1, "every difference −0.1: sd 0");
    assert_eq!(Verdict::of(-1, q.direction()), Verdict::Reproduces);
    assert_eq!(Verdict::of(-1, 1), Verdict::Contradicts);
    assert_eq!(Verdict::of(-1, 0), Verdict::Unresolved);
    // A diverged road (NaN) leaves the pair out.
    let r = Paired::of(&[1.0, f64::NAN, 3.0], &[0.9, 1.8, 2.7]);
    assert_eq!(r.difference.n, 2);
}
