//! From a result to a design: the comparison baseline, design ids, the
//! knee, `isdlab design`, design files and exact re-runs, fronts confirmed
//! on the reference, built-in configurations.
//!
//! Every re-run is checked against the row it came from: bit for bit on
//! the cpu backend (the same lanes), within the cross-check's tolerance
//! where the row came from the GPU and the re-run runs on the cpu.

mod common;
use common::isdlab;

use std::path::{Path, PathBuf};

use serde_json::Value;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isdlab-design-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

fn ok(args: &[&str]) -> String {
    let (code, stdout, stderr) = isdlab(args);
    assert_eq!(code, 0, "isdlab {args:?}: {stderr}");
    stdout
}

fn json(args: &[&str]) -> Value {
    let out = ok(args);
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("not JSON ({e}): {out}"))
}

use common::gpu_run as gpu_ok;

/// The rows of a CSV file as (header, rows of fields), quoted fields
/// undone.
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = isdlab::report::design::csv_fields(lines.next().unwrap());
    let rows = lines.map(isdlab::report::design::csv_fields).collect();
    (header, rows)
}

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

/// `design DIR PICK --out FILE` then `simulate --design FILE --json`: the
/// re-run's JSON.
fn round_trip(dir: &Path, pick: &[&str], file: &Path, extra: &[&str]) -> Value {
    let mut a = vec!["design", &s(dir)[..]]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>();
    a.extend(pick.iter().map(|p| p.to_string()));
    a.extend(["--out".to_string(), s(file)]);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    ok(&a);
    let f = s(file);
    let mut b = vec!["simulate", "--design", &f, "--json"];
    b.extend_from_slice(extra);
    json(&b)
}

/// The re-run reproduces its row: compared, and exact where `exact`.
fn assert_reproduces(v: &Value, exact: bool) {
    let c = &v["design_check"];
    assert_eq!(c["compared"], true, "{c}");
    assert_eq!(c["reproduces"], true, "{c}");
    if exact {
        assert_eq!(c["exact"], true, "bit for bit: {c}");
        for x in c["values"].as_array().unwrap() {
            assert_eq!(x["recorded"], x["rerun"], "{x}");
        }
    }
    assert!(!c["values"].as_array().unwrap().is_empty(), "{c}");
    assert_eq!(
        v["design"], c["id"],
        "the re-run is the recorded design: {c}"
    );
}

#[test]
fn compare_passive_is_the_plain_passive_run_bit_for_bit() {
    // --params sets the simulated design only; --compare passive runs the
    // configuration's own values, the passive car of every study.
    let with = json(&[
        "simulate",
        "--topology",
        "L4",
        "--params",
        "kf=20000,cf=1500,bf=300",
        "--compare",
        "passive",
        "--duration",
        "1.5",
        "--json",
    ]);
    let plain = json(&["simulate", "--duration", "1.5", "--json"]);
    assert_eq!(with["compare"]["metrics"], plain["metrics"], "bit for bit");
    assert_eq!(with["compare"]["params"], plain["params"]);
    assert_eq!(with["compare"]["params"]["cf"].as_f64(), Some(1800.0));
    assert_eq!(
        with["params"]["cf"].as_f64(),
        Some(1500.0),
        "the design keeps its own"
    );
    assert_eq!(with["compare"]["design"], plain["design"]);
    // On another configuration too (a built-in one), and with
    // --compare-params the comparison takes its own values.
    let with = json(&[
        "simulate",
        "--topology",
        "L6",
        "--params",
        "cf=900",
        "--compare",
        "passive",
        "--config",
        "liu2023",
        "--duration",
        "1.5",
        "--json",
    ]);
    let plain = json(&[
        "simulate",
        "--config",
        "liu2023",
        "--duration",
        "1.5",
        "--json",
    ]);
    assert_eq!(with["compare"]["metrics"], plain["metrics"]);
    let own = json(&[
        "simulate",
        "--topology",
        "L4",
        "--compare",
        "passive",
        "--compare-params",
        "cf=1500",
        "--duration",
        "1.5",
        "--json",
    ]);
    let at = json(&[
        "simulate",
        "--params",
        "cf=1500",
        "--duration",
        "1.5",
        "--json",
    ]);
    assert_eq!(own["compare"]["metrics"], at["metrics"]);
    assert_ne!(own["compare"]["metrics"], plain["metrics"]);
    // The table names both parameter sets.
    let table = ok(&[
        "simulate",
        "--topology",
        "L4",
        "--params",
        "kf=20000",
        "--compare",
        "passive",
        "--duration",
        "1",
    ]);
    assert!(
        table.contains("values: Kf=25000,Kr=22000,kf=20000,kr=22000,cf=1800"),
        "{table}"
    );
    assert!(table.contains("compare: passive (K | c) at Kf=25000,Kr=22000,cf=1800,cr=1500 (the configuration's values)"), "{table}");
}

#[test]
fn an_optimisation_row_reruns_exactly_and_its_knee_is_marked_once() {
    let root = tmp("optimize");
    let out = root.join("l4");
    let stdout = ok(&[
        "optimize",
        "--topology",
        "L4",
        "--pop",
        "24",
        "--gens",
        "8",
        "--out",
        &s(&out),
        "--quiet",
    ]);
    // The summary prints the knee and the best per objective.
    assert!(stdout.contains("knee:    design "), "{stdout}");
    assert!(
        stdout.contains("best BA ") && stdout.contains("best PA "),
        "{stdout}"
    );
    let (h, rows) = csv(&out.join("pareto.csv"));
    assert!(!rows.is_empty(), "a feasible front");
    let knees: Vec<&Vec<String>> = rows.iter().filter(|r| r[col(&h, "knee")] == "1").collect();
    assert_eq!(knees.len(), 1, "one knee");
    // The knee maximises the smallest improvement over passive.
    let passive: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("passive.json")).unwrap()).unwrap();
    let score = |r: &Vec<String>| {
        ["body_acc_rms", "roll_acc_rms", "pitch_acc_rms"]
            .iter()
            .map(|o| {
                1.0 - r[col(&h, o)].parse::<f64>().unwrap()
                    / passive["metrics"][o].as_f64().unwrap()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let best = rows.iter().map(score).fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(score(knees[0]), best);
    assert!(best > 0.0, "a knee better than passive in every objective");
    // `params` is what --params takes: the row re-runs with one command.
    let params = &knees[0][col(&h, "params")];
    let v = json(&["simulate", "--topology", "L4", "--params", params, "--json"]);
    for o in [
        "body_acc_rms",
        "roll_acc_rms",
        "pitch_acc_rms",
        "dtl_rms",
        "sws_rms",
    ] {
        assert_eq!(
            v["metrics"][o].as_f64().unwrap().to_string(),
            knees[0][col(&h, o)],
            "{o} of --params {params}"
        );
    }
    assert_eq!(v["design"].as_str().unwrap(), knees[0][col(&h, "design")]);
    // The design file re-runs the knee bit for bit.
    let v = round_trip(&out, &["--knee"], &root.join("knee.toml"), &[]);
    assert_reproduces(&v, true);
    assert_eq!(v["backend"], "cpu");
    // A population row, by a prefix of its id.
    let (ph, prow) = csv(&out.join("population.csv"));
    let id = &prow[prow.len() - 1][col(&ph, "design")];
    let v = round_trip(&out, &["--id", &id[..8]], &root.join("row.toml"), &[]);
    assert_reproduces(&v, true);
    // As --config, the design file is the conditions: its passive run is
    // the optimiser's passive reference.
    let as_config = json(&[
        "simulate",
        "--config",
        &s(&root.join("knee.toml")),
        "--json",
    ]);
    assert_eq!(as_config["metrics"], passive["metrics"]);
    // run.json records the knee with its changes.
    let run: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(
        run["knee"]["design"].as_str().unwrap(),
        knees[0][col(&h, "design")]
    );
    assert!(run["knee"]["change_pct"]["body_acc_rms"].as_f64().unwrap() < 0.0);
    // --compare passive beside the design is the passive reference.
    let v = json(&[
        "simulate",
        "--design",
        &s(&root.join("knee.toml")),
        "--compare",
        "passive",
        "--json",
    ]);
    assert_eq!(v["compare"]["metrics"], passive["metrics"]);
}

#[test]
fn a_robust_row_reruns_over_the_same_realisations_to_its_mean() {
    let root = tmp("robust");
    let out = root.join("r");
    ok(&[
        "optimize",
        "--topology",
        "L4",
        "--pop",
        "16",
        "--gens",
        "6",
        "--roads",
        "3",
        "--duration",
        "2",
        "--out",
        &s(&out),
        "--quiet",
    ]);
    let (h, rows) = csv(&out.join("population.csv"));
    let id = &rows[0][col(&h, "design")];
    let v = round_trip(&out, &["--id", id], &root.join("r.toml"), &[]);
    assert_reproduces(&v, true);
    let mc = &v["monte_carlo"];
    assert_eq!(mc["roads"], 3);
    // The row's objectives are the means over the three roads.
    assert_eq!(
        mc["mean"]["body_acc_rms"].as_f64().unwrap().to_string(),
        rows[0][col(&h, "body_acc_rms")]
    );
    // Other conditions are another design: flags that change them skip
    // the comparison.
    let v = json(&[
        "simulate",
        "--design",
        &s(&root.join("r.toml")),
        "--roads",
        "2",
        "--json",
    ]);
    assert_eq!(v["design_check"]["compared"], false);
    assert_ne!(v["design"], v["design_check"]["id"]);
}

#[test]
fn a_search_row_of_an_indexed_network_reruns_exactly() {
    let root = tmp("search");
    let out = root.join("s");
    let stdout = ok(&[
        "optimize",
        "--networks",
        "L4,K | b1 - (k1 | c1 - (k2 | c2))",
        "--pop",
        "24",
        "--gens",
        "8",
        "--out",
        &s(&out),
        "--quiet",
    ]);
    assert!(stdout.contains("knee: design "), "{stdout}");
    let (h, rows) = csv(&out.join("combined_pareto.csv"));
    assert_eq!(rows.iter().filter(|r| r[col(&h, "knee")] == "1").count(), 1);
    // `parameters` is what --params takes.
    let row = &rows[0];
    let v = json(&[
        "simulate",
        "--topology",
        &row[col(&h, "expression")],
        "--params",
        &row[col(&h, "parameters")],
        "--json",
    ]);
    assert_eq!(
        v["metrics"]["pitch_acc_rms"].as_f64().unwrap().to_string(),
        row[col(&h, "pitch_acc_rms")]
    );
    assert_eq!(v["design"].as_str().unwrap(), row[col(&h, "design")]);
    // A row of the indexed network's island.
    let (nh, nets) = csv(&out.join("networks.csv"));
    let indexed = nets
        .iter()
        .find(|n| n[col(&nh, "expression")].contains("k2"))
        .expect("the indexed network");
    let island = out.join("networks").join(&indexed[col(&nh, "id")]);
    let (ih, irows) = csv(&island.join("population.csv"));
    let id = &irows[irows.len() / 2][col(&ih, "design")];
    let v = round_trip(&out, &["--id", id], &root.join("i.toml"), &[]);
    assert_reproduces(&v, true);
    assert!(
        v["params"]["k2f"].is_number(),
        "indexed values: {}",
        v["params"]
    );
    assert_eq!(v["expression"], indexed[col(&nh, "expression")].as_str());
    // networks.csv: the knee's changes come from one design.
    for n in &nets {
        if n[col(&nh, "knee_design")].is_empty() {
            continue;
        }
        let island = out
            .join("networks")
            .join(&n[col(&nh, "id")])
            .join("pareto.csv");
        let (ih, irows) = csv(&island);
        let knee = irows
            .iter()
            .find(|r| r[col(&ih, "knee")] == "1")
            .expect("the island's knee");
        assert_eq!(knee[col(&ih, "design")], n[col(&nh, "knee_design")]);
        assert_eq!(knee[col(&ih, "params")], n[col(&nh, "knee_params")]);
    }
    // The knee of the combined front re-runs too.
    let v = round_trip(&out, &["--knee"], &root.join("k.toml"), &[]);
    assert_reproduces(&v, true);
}

#[test]
fn a_scan_row_and_a_monte_carlo_row_rerun_exactly() {
    let root = tmp("scan");
    let out = root.join("grid");
    ok(&[
        "scan",
        "--grid",
        "kf=6000:10000:3,kr=6000:9000:2",
        "--params",
        "cf=1930,cr=1290,bf=520,br=350",
        "--topology",
        "L4,passive",
        "--out",
        &s(&out),
        "--quiet",
    ]);
    let (h, rows) = csv(&out.join("scan.csv"));
    assert_eq!(h.last().map(String::as_str), Some("design"));
    // Passive rows at every grid point are one design: L4's values do not
    // enter it.
    let passive: Vec<&String> = rows
        .iter()
        .filter(|r| r[0] == "passive")
        .map(|r| &r[col(&h, "design")])
        .collect();
    assert!(passive.windows(2).all(|w| w[0] == w[1]), "{passive:?}");
    let listing = ok(&["design", &s(&out)]);
    assert!(listing.contains("designs on the front"), "{listing}");
    let v = round_trip(&out, &["--knee"], &root.join("k.toml"), &[]);
    assert_reproduces(&v, true);
    assert_eq!(
        v["design_check"]["values"].as_array().unwrap().len(),
        isdlab::engine::metrics::METRIC_COUNT,
        "every metric"
    );
    let v = round_trip(
        &out,
        &["--id", &rows[1][col(&h, "design")]],
        &root.join("r.toml"),
        &[],
    );
    assert_reproduces(&v, true);
    // Monte Carlo: the row's means over the realisations, perturbed keys
    // drawn per realisation.
    let mc = root.join("mc");
    ok(&[
        "scan",
        "--grid",
        "kf=7000:9000:2",
        "--params",
        "cf=1930,cr=1290,bf=520,br=350",
        "--topology",
        "L4",
        "--roads",
        "2",
        "--perturb",
        "vehicle.sprung_mass=normal:1410:30",
        "--duration",
        "2",
        "--out",
        &s(&mc),
        "--quiet",
    ]);
    let (sh, srows) = csv(&mc.join("samples.csv"));
    let (mh, mrows) = csv(&mc.join("scan.csv"));
    assert_eq!(srows[0][col(&sh, "design")], mrows[0][col(&mh, "design")]);
    let v = round_trip(
        &mc,
        &["--id", &mrows[1][col(&mh, "design")]],
        &root.join("m.toml"),
        &[],
    );
    assert_reproduces(&v, true);
    assert_eq!(
        v["monte_carlo"]["mean"]["roll_acc_rms"]
            .as_f64()
            .unwrap()
            .to_string(),
        mrows[1][col(&mh, "roll_acc_rms_mean")]
    );
}

#[test]
fn an_edited_design_file_is_not_compared_and_a_bad_one_is_refused() {
    let root = tmp("edited");
    let out = root.join("g");
    ok(&[
        "scan",
        "--grid",
        "kf=8000:9000:2",
        "--params",
        "cf=1930,cr=1290,bf=520,br=350",
        "--topology",
        "L4",
        "--duration",
        "1",
        "--out",
        &s(&out),
        "--quiet",
    ]);
    let (h, rows) = csv(&out.join("scan.csv"));
    let f = root.join("d.toml");
    ok(&[
        "design",
        &s(&out),
        "--id",
        &rows[0][col(&h, "design")],
        "--out",
        &s(&f),
    ]);
    let text = std::fs::read_to_string(&f).unwrap();
    let edited = root.join("e.toml");
    std::fs::write(&edited, text.replace("kf = 8000.0", "kf = 8100.0")).unwrap();
    let v = json(&["simulate", "--design", &s(&edited), "--json"]);
    assert_eq!(
        v["design_check"]["compared"], false,
        "{}",
        v["design_check"]
    );
    assert_eq!(
        v["params"]["kf"].as_f64(),
        Some(8100.0),
        "the edited value runs"
    );
    // Bad input: named, exit 2.
    let bad = root.join("b.toml");
    std::fs::write(&bad, text.replace("kf = 8000.0", "kq = 8000.0")).unwrap();
    common::assert_bad_input(&["simulate", "--design", &s(&bad)], "kq");
    common::assert_bad_input(
        &["simulate", "--design", &s(&root.join("none.toml"))],
        "design file",
    );
    common::assert_bad_input(
        &["simulate", "--design", &s(&f), "--config", &s(&f)],
        "--config",
    );
    common::assert_bad_input(&["design", &s(&out), "--id", "zz"], "hex");
    common::assert_bad_input(
        &["design", &s(&out), "--id", "0000000000000000"],
        "no design",
    );
    common::assert_bad_input(&["design", &s(&root)], "run.json");
    // A row whose values were edited no longer gives its id.
    let scan = out.join("scan.csv");
    let t = std::fs::read_to_string(&scan).unwrap();
    std::fs::write(&scan, t.replacen("L4,8000,", "L4,8001,", 1)).unwrap();
    common::assert_bad_input(
        &["design", &s(&out), "--id", &rows[0][col(&h, "design")]],
        "edited",
    );
}

#[test]
fn built_in_configurations_work_from_any_directory() {
    let empty = tmp("empty");
    let run = |args: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_isdlab"))
            .args(args)
            .current_dir(&empty)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let v: Value = serde_json::from_str(&run(&[
        "simulate",
        "--config",
        "liu2023",
        "--duration",
        "1",
        "--json",
    ]))
    .unwrap();
    // The same run as the repository's file gives.
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/liu2023.toml");
    let w = json(&[
        "simulate",
        "--config",
        &s(&file),
        "--duration",
        "1",
        "--json",
    ]);
    assert_eq!(v["metrics"], w["metrics"]);
    assert_eq!(
        run(&["config", "--show", "liu2023"]),
        std::fs::read_to_string(&file).unwrap()
    );
    assert!(run(&["config", "--list"])
        .lines()
        .any(|l| l.starts_with("liu2023 ")));
    // `isdlab config` names the built-ins and stays the defaults' TOML.
    let defaults = run(&["config"]);
    assert!(defaults.lines().next().unwrap().contains("liu2023"));
    assert_eq!(
        isdlab::config::Config::from_toml_str(&defaults).unwrap(),
        isdlab::config::Config::default()
    );
    // Every section, also those a file leaves out at their defaults.
    for section in ["[comfort]", "[problem]", "[metrics]"] {
        assert!(defaults.contains(section), "{section}");
    }
    // A missing path that names a built-in says so.
    let (code, _, stderr) = isdlab(&["simulate", "--config", "/nonexistent/configs/liu2023.toml"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("--config liu2023"), "{stderr}");
}

#[test]
fn a_gpu_front_is_confirmed_on_the_reference_and_its_designs_rerun() {
    let root = tmp("gpu");
    let out = root.join("o");
    let Some(stdout) = gpu_ok(&[
        "optimize",
        "--topology",
        "L4",
        "--pop",
        "24",
        "--gens",
        "8",
        "--backend",
        "gpu",
        "--out",
        &s(&out),
        "--quiet",
    ]) else {
        return;
    };
    assert!(stdout.contains("reference (cpu, f64): "), "{stdout}");
    let (h, rows) = csv(&out.join("pareto.csv"));
    for c in [
        "ref_body_acc_rms",
        "ref_cv",
        "confirmed",
        "within_tolerance",
    ] {
        col(&h, c);
    }
    // The reference's values agree with the GPU's within the cross-check's
    // tolerance, and its verdict is its own cv.
    for r in &rows {
        for o in [
            "body_acc_rms",
            "roll_acc_rms",
            "pitch_acc_rms",
            "dtl_rms",
            "sws_rms",
        ] {
            let (g, c): (f64, f64) = (
                r[col(&h, o)].parse().unwrap(),
                r[col(&h, &format!("ref_{o}"))].parse().unwrap(),
            );
            assert!((g - c).abs() <= 1e-3 * c.abs(), "{o}: gpu {g} cpu {c}");
        }
        let cv: f64 = r[col(&h, "ref_cv")].parse().unwrap();
        assert_eq!(r[col(&h, "confirmed")] == "1", cv <= 0.0);
    }
    let knee = rows
        .iter()
        .find(|r| r[col(&h, "knee")] == "1")
        .expect("a knee");
    assert_eq!(knee[col(&h, "confirmed")], "1", "the knee is confirmed");
    let v = round_trip(&out, &["--knee"], &root.join("k.toml"), &[]);
    assert_eq!(v["backend"], "gpu", "on the backend the row came from");
    assert_reproduces(&v, false);
    let v = json(&[
        "simulate",
        "--design",
        &s(&root.join("k.toml")),
        "--backend",
        "cpu",
        "--json",
    ]);
    assert_reproduces(&v, false);
    // A scan on the GPU re-runs the same way.
    let sc = root.join("scan");
    gpu_ok(&[
        "scan",
        "--grid",
        "kf=7000:9000:2",
        "--params",
        "cf=1930,cr=1290,bf=520,br=350",
        "--topology",
        "L4",
        "--backend",
        "gpu",
        "--out",
        &s(&sc),
        "--quiet",
    ])
    .unwrap();
    let (sh, srows) = csv(&sc.join("scan.csv"));
    let v = round_trip(
        &sc,
        &["--id", &srows[0][col(&sh, "design")]],
        &root.join("s.toml"),
        &[],
    );
    assert_eq!(v["backend"], "gpu");
    assert_reproduces(&v, false);
}

#[test]
fn a_gpu_search_counts_its_unconfirmed_points_and_reruns_an_indexed_row() {
    let root = tmp("gpu-search");
    let out = root.join("s");
    let Some(stdout) = gpu_ok(&[
        "optimize",
        "--networks",
        "passive,L4,K | b1 - (k1 | c1 - (k2 | c2))",
        "--pop",
        "16",
        "--gens",
        "6",
        "--backend",
        "gpu",
        "--out",
        &s(&out),
        "--quiet",
    ]) else {
        return;
    };
    assert!(stdout.contains("front points not confirmed"), "{stdout}");
    let (h, rows) = csv(&out.join("combined_pareto.csv"));
    for c in ["ref_pitch_acc_rms", "confirmed", "within_tolerance"] {
        col(&h, c);
    }
    let run: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    let unconfirmed = rows
        .iter()
        .filter(|r| r[col(&h, "confirmed")] == "0")
        .count();
    assert_eq!(run["confirmation"]["front_unconfirmed"], unconfirmed);
    let (nh, nets) = csv(&out.join("networks.csv"));
    for n in &nets {
        assert!(
            !n[col(&nh, "unconfirmed")].is_empty(),
            "a GPU search counts every island's"
        );
    }
    if let Some(row) = rows
        .iter()
        .find(|r| r[col(&h, "expression")].contains("k2"))
    {
        let v = round_trip(
            &out,
            &["--id", &row[col(&h, "design")]],
            &root.join("i.toml"),
            &[],
        );
        assert_reproduces(&v, false);
    }
}

#[test]
fn a_merged_gpu_search_carries_the_confirmation_of_one_run() {
    let root = tmp("gpu-merge");
    let args = |out: &Path, shard: Option<&str>| {
        let mut a: Vec<String> = [
            "optimize",
            "--networks",
            "L4,L6",
            "--pop",
            "16",
            "--gens",
            "5",
            "--backend",
            "gpu",
            "--duration",
            "2",
            "--quiet",
            "--out",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.push(s(out));
        if let Some(sh) = shard {
            a.extend(["--shard".to_string(), sh.to_string()]);
        }
        a
    };
    let run = |a: Vec<String>| {
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        gpu_ok(&a)
    };
    if run(args(&root.join("whole"), None)).is_none() {
        return;
    }
    let shards = [root.join("s1"), root.join("s2")];
    run(args(&shards[0], Some("1/2"))).unwrap();
    run(args(&shards[1], Some("2/2"))).unwrap();
    let (code, _, stderr) = common::merge(&shards, &root.join("merged"));
    assert_eq!(code, 0, "{stderr}");
    for f in ["combined_pareto.csv", "networks.csv"] {
        assert_eq!(
            std::fs::read(root.join("whole").join(f)).unwrap(),
            std::fs::read(root.join("merged").join(f)).unwrap(),
            "{f}"
        );
    }
    let (h, _) = csv(&root.join("merged").join("combined_pareto.csv"));
    col(&h, "confirmed");
}

/// The relative constraint g = m/b − 1 of a row's metric against the
/// passive value.
fn over(row: &[String], h: &[String], passive: &Value, name: &str) -> f64 {
    row[col(h, name)].parse::<f64>().unwrap() / passive["metrics"][name].as_f64().unwrap() - 1.0
}

#[test]
fn objectives_and_constraints_by_name_drive_the_front_on_both_backends() {
    let root = tmp("goals");
    let goals = [
        "--objectives",
        "aw_z,roll_acc_rms,pitch_acc_rms",
        "--constraints",
        "sws_rms_max<=passive,dtl_rms_max<=passive",
    ];
    let run = |out: &Path, backend: &str, extra: &[&str]| {
        let o = s(out);
        let mut a = vec![
            "optimize",
            "--topology",
            "L4",
            "--pop",
            "16",
            "--gens",
            "3",
            "--duration",
            "2",
            "--backend",
            backend,
            "--out",
            &o,
            "--quiet",
        ];
        a.extend_from_slice(&goals);
        a.extend_from_slice(extra);
        a.iter().map(|x| x.to_string()).collect::<Vec<_>>()
    };
    let cpu = root.join("cpu");
    let args = run(&cpu, "cpu", &[]);
    let stdout = ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(
        stdout.contains("best aw_z ") && stdout.contains("best RA "),
        "{stdout}"
    );
    let passive: Value =
        serde_json::from_str(&std::fs::read_to_string(cpu.join("passive.json")).unwrap()).unwrap();
    for file in ["pareto.csv", "population.csv"] {
        let (h, rows) = csv(&cpu.join(file));
        // The objectives, then each constrained metric once.
        assert_eq!(
            &h[6..12],
            [
                "aw_z",
                "roll_acc_rms",
                "pitch_acc_rms",
                "cv",
                "sws_rms_max",
                "dtl_rms_max"
            ],
            "{h:?}"
        );
        assert!(!h.contains(&"body_acc_rms".to_string()), "{h:?}");
        // cv is the two constraints' violation against passive's worst
        // corners, to roundoff.
        for r in &rows {
            let want = over(r, &h, &passive, "sws_rms_max").max(0.0)
                + over(r, &h, &passive, "dtl_rms_max").max(0.0);
            let cv: f64 = r[col(&h, "cv")].parse().unwrap();
            assert!(
                (cv - want).abs() <= 1e-12 * want.max(1.0),
                "{cv} against {want}"
            );
        }
    }
    let record: Value =
        serde_json::from_str(&std::fs::read_to_string(cpu.join("run.json")).unwrap()).unwrap();
    assert_eq!(
        record["context"]["objectives"],
        serde_json::json!(["aw_z", "roll_acc_rms", "pitch_acc_rms"])
    );
    assert_eq!(
        record["context"]["constraints"],
        serde_json::json!(["sws_rms_max<=passive", "dtl_rms_max<=passive"])
    );
    // The design listing shows the problem's metrics; the knee re-runs
    // bit for bit.
    let listing = ok(&["design", &s(&cpu)]);
    assert!(
        listing.contains("aw_z %") && listing.contains("dtl_rms_max %"),
        "{listing}"
    );
    let v = round_trip(&cpu, &["--knee"], &root.join("knee.toml"), &[]);
    assert_reproduces(&v, true);
    // A resume under other goals is refused.
    let mut other = run(&cpu, "cpu", &["--resume", "--gens", "4"]);
    let k = other
        .iter()
        .position(|a| a == "aw_z,roll_acc_rms,pitch_acc_rms")
        .unwrap();
    other[k] = "body_acc_rms,roll_acc_rms".into();
    let (code, _, stderr) = isdlab(&other.iter().map(String::as_str).collect::<Vec<_>>());
    assert_ne!(code, 0, "a resume under other objectives: {stderr}");
    // On the GPU: the same problem, its front confirmed on the reference
    // by the same names.
    let gpu = root.join("gpu");
    let args = run(&gpu, "gpu", &[]);
    if gpu_ok(&args.iter().map(String::as_str).collect::<Vec<_>>()).is_some() {
        let (h, rows) = csv(&gpu.join("pareto.csv"));
        assert!(!rows.is_empty());
        for c in [
            "aw_z",
            "ref_aw_z",
            "ref_sws_rms_max",
            "ref_dtl_rms_max",
            "confirmed",
        ] {
            col(&h, c);
        }
        for r in &rows {
            let (g, c): (f64, f64) = (
                r[col(&h, "aw_z")].parse().unwrap(),
                r[col(&h, "ref_aw_z")].parse().unwrap(),
            );
            assert!(
                (g / c - 1.0).abs() < 1e-3,
                "aw_z {g} on the GPU, {c} on the reference"
            );
        }
    }
    // Bad names and forms are bad input that names the flag.
    let o = s(&root.join("bad"));
    common::assert_bad_input(
        &[
            "optimize",
            "--topology",
            "L4",
            "--objectives",
            "aw_q",
            "--out",
            &o,
        ],
        "--objectives",
    );
    common::assert_bad_input(
        &[
            "optimize",
            "--topology",
            "L4",
            "--constraints",
            "aw_z=1",
            "--out",
            &o,
        ],
        "--constraints",
    );
    common::assert_bad_input(
        &[
            "optimize",
            "--problem",
            "zdt1",
            "--objectives",
            "aw_z",
            "--out",
            &o,
        ],
        "--objectives",
    );
}

#[test]
fn a_scans_front_is_judged_by_its_own_objectives() {
    let root = tmp("scan-goals");
    let out = root.join("scan");
    ok(&[
        "scan",
        "--inertance",
        "200:5000:7",
        "--topology",
        "L1,L4",
        "--duration",
        "2",
        "--objectives",
        "aw_z",
        "--constraints",
        "none",
        "--out",
        &s(&out),
        "--quiet",
    ]);
    // One objective, no constraint: the front is the row of least aw_z.
    let (h, rows) = csv(&out.join("scan.csv"));
    let least = rows
        .iter()
        .min_by(|a, b| {
            let v = |r: &Vec<String>| r[col(&h, "aw_z")].parse::<f64>().unwrap();
            v(a).total_cmp(&v(b))
        })
        .unwrap();
    let front = json(&["design", &s(&out), "--json"]);
    let designs = front["designs"].as_array().unwrap();
    assert_eq!(designs.len(), 1, "{front}");
    assert_eq!(designs[0]["id"].as_str().unwrap(), least[col(&h, "design")]);
    assert_eq!(designs[0]["objectives"], serde_json::json!(["aw_z"]));
}
