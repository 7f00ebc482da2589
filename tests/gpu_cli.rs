//! The GPU command-line contract: `simulate --backend gpu` and `crosscheck`.
//! Under CI (CI=true) a missing adapter fails; elsewhere the tests say they
//! were skipped.

mod common;
use common::{isdlab, under_ci};

use serde_json::Value;

/// Runs a GPU command; None (skipped) when there is no adapter outside CI.
fn gpu_json(args: &[&str]) -> Option<Value> {
    let (code, stdout, stderr) = isdlab(args);
    if code != 0 && stderr.contains("no GPU adapter") {
        assert!(!under_ci(), "CI: no GPU adapter: {stderr}");
        eprintln!("SKIPPED (no GPU adapter): {stderr}");
        return None;
    }
    assert_eq!(code, 0, "isdlab {args:?}: {stderr}");
    Some(serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("not JSON ({e}): {stdout}")))
}

#[test]
fn simulate_on_the_gpu_prints_the_cpu_contract_plus_the_adapter() {
    let Some(g) = gpu_json(&[
        "simulate",
        "--backend",
        "gpu",
        "--json",
        "--topology",
        "L4",
        "--duration",
        "1.5",
    ]) else {
        return;
    };
    let c = gpu_json(&[
        "simulate",
        "--backend",
        "cpu",
        "--json",
        "--topology",
        "L4",
        "--duration",
        "1.5",
    ])
    .unwrap();
    assert_eq!(g["backend"], "gpu");
    assert!(g["adapter"]["name"].as_str().is_some_and(|s| !s.is_empty()));
    assert!(g["adapter"]["driver"].is_string());
    assert_eq!(g["diverged"], false);
    for (name, v) in c["metrics"].as_object().unwrap() {
        let (a, b) = (v.as_f64().unwrap(), g["metrics"][name].as_f64().unwrap());
        let tol = if name.ends_with("_peak") { 2e-3 } else { 1e-3 };
        assert!((a - b).abs() <= tol * a.abs(), "{name}: cpu {a} gpu {b}");
    }
}

#[test]
fn crosscheck_json_reports_every_metric_and_passes() {
    let Some(v) = gpu_json(&["crosscheck", "--lanes", "36", "--seed", "3", "--json"]) else {
        return;
    };
    assert_eq!(v["lanes"], 36);
    assert_eq!(v["pass"], true);
    assert_eq!(v["topologies"].as_array().unwrap().len(), 9);
    for name in [
        "body_acc_rms",
        "roll_acc_rms",
        "pitch_acc_rms",
        "sws_rms",
        "dtl_rms",
        "ltr_peak",
        "roll_angle_peak",
        "roll_acc_peak",
        "final_speed",
    ] {
        let m = &v["metrics"][name];
        let (max, median) = (
            m["max_rel"].as_f64().unwrap(),
            m["median_rel"].as_f64().unwrap(),
        );
        assert!(
            median <= max && max <= m["tolerance"].as_f64().unwrap(),
            "{name}: {m}"
        );
    }
    assert!(v["max_rel"].as_f64().unwrap() <= 2e-3);
    assert!(v["adapter"]["name"].is_string());
}

#[test]
fn simulate_gpu_out_dir_writes_the_time_series_from_gpu_states() {
    let dir = std::env::temp_dir().join(format!("isdlab-gpu-out-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_string_lossy().to_string();
    let Some(_) = gpu_json(&[
        "simulate",
        "--backend",
        "gpu",
        "--json",
        "--duration",
        "0.5",
        "--every",
        "5",
        "--out",
        &d,
    ]) else {
        return;
    };
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 101);
    let m: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["backend"], "gpu");
    let _ = std::fs::remove_dir_all(&dir);
}
