//! The reproduction of Liu et al. (2023): the quarter-car and the 14-DOF
//! model judge the paper's Table 3 optimum of L4 alike where both apply,
//! the study's lanes are the ones `simulate` runs, its statistics, and
//! `isdlab reproduce liu2023`'s files and errors.

mod common;
use common::{assert_bad_input, isdlab};

use isdlab::config::Config;
use isdlab::engine::{BatchEvaluator, CpuBackend, Lane};
use isdlab::studies::liu2023::{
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

#[test]
fn reproduce_writes_every_file_and_prints_its_report() {
    let dir = std::env::temp_dir().join(format!("isdlab-reproduce-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_string_lossy().to_string();
    let (code, stdout, stderr) = isdlab(&[
        "reproduce",
        "liu2023",
        "--seeds",
        "3",
        "--out",
        &d,
        "--quiet",
    ]);
    assert_eq!(code, 0, "{stderr}");
    for f in isdlab::report::liu2023::FILES {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let report = std::fs::read_to_string(dir.join("report.md")).expect("report.md");
    assert_eq!(report, stdout);
    for section in [
        "## Table 2",
        "## Table 4 on isdlab defaults",
        "## Table 4 on configs/liu2023.toml",
        "## The paper's Table 4 against its own Table 2",
        "the linear quarter-car",
        "## Fishhook-brake on configs/liu2023.toml",
        "the 0.4–4 Hz claim",
        "## What reproduces",
    ] {
        assert!(report.contains(section), "no '{section}'");
    }
    let csv = std::fs::read_to_string(dir.join("table4.csv")).expect("table4.csv");
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines.len(),
        1 + 2 * 4 * 5,
        "header and 2 set-ups × 4 networks × 5 metrics"
    );
    assert!(
        lines[0].starts_with("setup,network,metric,unit,paper_rms,paper_change_pct,passive_mean")
    );
    // The paper's Table 4 beside isdlab's: L4's BA, 0.6542 and −24.67 %.
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("liu2023,L4,body_acc_rms,m/s²,0.6542,-24.67")),
        "{csv}"
    );
    let rows = |f: &str| {
        std::fs::read_to_string(dir.join(f))
            .expect(f)
            .lines()
            .count()
    };
    assert_eq!(rows("fishhook.csv"), 1 + 2 * 4 * 3);
    assert_eq!(rows("quarter_car.csv"), 1 + 2 * 4 * 3);
    assert_eq!(rows("psd_band.csv"), 1 + 2 * 4 * 3 * 2);
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).expect("run.json"))
            .expect("JSON");
    assert_eq!(run["study"], "liu2023");
    assert_eq!(run["road_seeds"], serde_json::json!([1, 2, 3]));
    assert_eq!(run["candidates"][0]["values"]["br"], 4514.0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn reproduce_compares_a_network_of_ones_own() {
    let (code, stdout, stderr) = isdlab(&[
        "reproduce",
        "liu2023",
        "--seeds",
        "2",
        "--network",
        "K | b1 - (k1 | c1):k1f=15000,c1f=1400,b1f=220",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("k1f=15000, c1f=1400, b1f=220"), "{stdout}");
    assert!(!stdout.contains("(Table 3)"));
}

#[test]
fn reproduce_rejects_bad_input_by_name() {
    for (args, needle) in [
        (vec!["reproduce", "liu2023", "--seeds", "1"], "--seeds"),
        (vec!["reproduce", "liu2023", "--seeds", "1001"], "--seeds"),
        (vec!["reproduce", "liu2023", "--network", "L9"], "--network"),
        (vec!["reproduce", "liu2023", "--network", "L4:kf=abc"], "kf"),
        (vec!["reproduce", "liu2023", "--network", "L4:kf=-5"], "kf"),
        (vec!["reproduce", "liu2023", "--network", "L4:kq=5"], "kq"),
        (vec!["reproduce", "liu2024"], "liu2024"),
    ] {
        assert_bad_input(&args, needle);
    }
}
