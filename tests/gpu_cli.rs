//! The GPU command-line contract: `simulate --backend gpu` and `crosscheck`.
//! Under CI (CI=true) a missing adapter fails; elsewhere the tests say they
//! were skipped.

mod common;
use common::{isdlab, under_ci};

use serde_json::Value;

/// Runs a GPU command; None (skipped) when there is no adapter outside CI.
fn gpu_json(args: &[&str]) -> Option<Value> {
    let stdout = common::gpu_run(args)?;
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
        // The cross-check's tolerance, from the metric schema.
        let tol = isdlab::engine::metrics::metric(name)
            .unwrap_or_else(|| panic!("{name} is not in the schema"))
            .tolerance;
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
    // The f32 roundoff ensemble: K members, a finite spread per metric, the
    // rule and its factor; the input probes as a diagnostic beside it.
    assert!(v["ensemble"].as_u64().unwrap() >= 8, "{v}");
    assert_eq!(v["threshold"]["spread_factor"], 20.0);
    assert!(v["rule"].as_str().unwrap().contains("spread"));
    for (name, m) in v["metrics"].as_object().unwrap() {
        let spread = m["spread"].as_f64().unwrap();
        assert!(spread >= 0.0 && spread.is_finite(), "{name}: {m}");
        assert!(m["max_sensitivity"].as_f64().is_some(), "{name}: {m}");
        assert!(m["max_threshold"].as_f64().unwrap() >= m["tolerance"].as_f64().unwrap());
    }
    for wall in [
        "gpu_wall_s",
        "cpu_wall_s",
        "ensemble_wall_s",
        "probes_wall_s",
    ] {
        assert!(v[wall].as_f64().unwrap() >= 0.0, "{wall}");
    }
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

#[test]
fn bench_runs_both_backends_on_the_same_lanes_and_reports_the_ratio() {
    let Some(v) = gpu_json(&[
        "bench",
        "--backend",
        "cpu,gpu",
        "--lanes",
        "16,40",
        "--duration",
        "0.05",
        "--repeat",
        "1",
        "--json",
    ]) else {
        return;
    };
    let results = v["results"].as_array().unwrap();
    assert_eq!(results.len(), 4);
    assert!(v["machine"]["adapter"]["name"].is_string());
    for lanes in ["16", "40"] {
        let rate = |backend: &str| {
            results
                .iter()
                .find(|r| r["backend"] == backend && r["lanes"] == lanes.parse::<u64>().unwrap())
                .map(|r| r["lane_seconds_per_s"].as_f64().unwrap())
                .unwrap()
        };
        let ratio = v["ratio_gpu_cpu"][lanes].as_f64().unwrap();
        assert!((ratio - rate("gpu") / rate("cpu")).abs() <= 1e-12 * ratio);
    }
    for r in results.iter().filter(|r| r["backend"] == "gpu") {
        let software = v["machine"]["adapter"]["device_type"] == "Cpu";
        assert_eq!(r["per_core"].is_number(), software, "{r}");
        assert_eq!(r["diverged"], 0);
    }
}

#[test]
fn auto_says_on_stderr_which_backend_it_took() {
    let (code, stdout, stderr) = isdlab(&[
        "bench",
        "--backend",
        "auto",
        "--lanes",
        "32",
        "--duration",
        "0.02",
        "--repeat",
        "1",
        "--json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap();
    let backend = v["results"][0]["backend"].as_str().unwrap().to_string();
    let line = stderr
        .lines()
        .find(|l| l.contains("backend auto:"))
        .unwrap_or_else(|| panic!("no announcement on stderr: {stderr}"));
    if line.contains("using it") || line.contains("using GPU adapter") {
        assert_eq!(backend, "gpu", "{line}");
    } else {
        assert_eq!(backend, "cpu", "{line}");
        assert!(line.contains("cpu backend"), "{line}");
    }
}

/// Runs `isdlab scan` on a backend into a fresh directory; None (skipped)
/// when the GPU has no adapter outside CI.
fn scan_rows(backend: &str, batch: &str, name: &str) -> Option<Vec<Vec<String>>> {
    let out = std::env::temp_dir().join(format!("isdlab-gpu-scan-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let (code, _, stderr) = isdlab(&[
        "scan",
        "--backend",
        backend,
        "--quiet",
        "--duration",
        "1",
        "--inertance",
        "0:3000:7",
        "--topology",
        "passive,L4,L5,L8",
        "--roads",
        "2",
        "--batch",
        batch,
        "--out",
        out.to_str().unwrap(),
    ]);
    if code != 0 && stderr.contains("no GPU adapter") {
        assert!(!under_ci(), "CI: no GPU adapter: {stderr}");
        eprintln!("SKIPPED (no GPU adapter): {stderr}");
        return None;
    }
    assert_eq!(code, 0, "{stderr}");
    let text = std::fs::read_to_string(out.join("scan.csv")).expect("scan.csv");
    let _ = std::fs::remove_dir_all(&out);
    Some(
        text.lines()
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect(),
    )
}

#[test]
fn a_gpu_scan_is_independent_of_its_batches_and_matches_the_cpu_within_tolerance() {
    let Some(small) = scan_rows("gpu", "3", "small") else {
        return;
    };
    let big = scan_rows("gpu", "4096", "big").expect("gpu");
    // Every lane is integrated on its own: batches, blocks and shards
    // never change a GPU result.
    assert_eq!(small, big);
    let cpu = scan_rows("cpu", "4096", "cpu").expect("cpu");
    assert_eq!(cpu[0], small[0], "same columns");
    for (c, g) in cpu.iter().zip(&small).skip(1) {
        assert_eq!(c[..3], g[..3], "same points");
        for (k, name) in small[0].iter().enumerate() {
            // Means of RMS metrics: the crosscheck's 1e-3 (peaks 2e-3; the
            // spread and the interval's ends are left out: a difference of
            // nearly equal numbers).
            let tol = if name.ends_with("rms_mean") {
                1e-3
            } else if name.ends_with("peak_mean") {
                2e-3
            } else {
                continue;
            };
            let (a, b): (f64, f64) = (c[k].parse().unwrap(), g[k].parse().unwrap());
            assert!(
                (a - b).abs() <= tol * a.abs(),
                "{} {} {name}: cpu {a} gpu {b}",
                c[0],
                c[1]
            );
        }
    }
}

#[test]
fn a_gpu_run_without_a_runtime_dir_prints_only_isdlabs_own_messages_and_eight_run_at_once() {
    let bin = env!("CARGO_BIN_EXE_isdlab");
    let spawn = || {
        std::process::Command::new(bin)
            .args([
                "simulate",
                "--backend",
                "gpu",
                "--duration",
                "0.5",
                "--json",
            ])
            .env_remove("XDG_RUNTIME_DIR")
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("spawn isdlab")
    };
    let children: Vec<_> = (0..8).map(|_| spawn()).collect();
    let outputs: Vec<_> = children
        .into_iter()
        .map(|c| c.wait_with_output().expect("wait"))
        .collect();
    let first_err = String::from_utf8_lossy(&outputs[0].stderr).to_string();
    if !outputs[0].status.success() && first_err.contains("no GPU adapter") {
        assert!(!under_ci(), "CI: no GPU adapter: {first_err}");
        eprintln!("SKIPPED (no GPU adapter): {first_err}");
        return;
    }
    let mut metrics = Vec::new();
    for (k, o) in outputs.iter().enumerate() {
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "process {k}: {err}");
        assert!(
            !err.contains("XDG_RUNTIME_DIR"),
            "process {k} printed driver noise: {err}"
        );
        let v: Value = serde_json::from_slice(&o.stdout).expect("json");
        metrics.push(v["metrics"].clone());
    }
    assert!(
        metrics.windows(2).all(|w| w[0] == w[1]),
        "eight identical runs"
    );
}
