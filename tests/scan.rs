//! `isdlab scan`, `merge` and Monte Carlo, end to end through the binary
//! (CPU backend; short manoeuvres so the suite stays quick).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;

use common::{assert_bad_input, isdlab};
use isdlab::config::Config;
use isdlab::engine::{BatchEvaluator, CpuBackend, Lane};
use isdlab::model::network::resolve;
use isdlab::report::scan::split_csv;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isdlab-scan-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn scan(args: &[&str]) -> (i32, String, String) {
    let mut a = vec!["scan", "--backend", "cpu", "--quiet", "--duration", "1"];
    a.extend_from_slice(args);
    isdlab(&a)
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn rows(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = read(p);
    let mut lines = text.lines();
    let header = split_csv(lines.next().expect("header"));
    (header, lines.map(split_csv).collect())
}

fn column(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

/// The reference: the CPU backend on the same lanes, one batch.
fn reference(
    cfg: &Config,
    topology: &str,
    params: &[(&str, f64)],
    seeds: &[u64],
) -> Vec<[f64; isdlab::engine::metrics::METRIC_COUNT]> {
    let topo = Arc::new(resolve(topology).expect("topology"));
    let lanes: Vec<Lane> = seeds
        .iter()
        .map(|&s| {
            let mut p = cfg.suspension;
            for (n, v) in params {
                p.set(n, *v).expect("param");
            }
            Lane {
                topology: topo.clone(),
                params: p,
                road_seed: s,
            }
        })
        .collect();
    CpuBackend::new()
        .evaluate(cfg, &lanes)
        .expect("evaluate")
        .iter()
        .map(|r| r.metrics.to_array())
        .collect()
}

fn one_second() -> Config {
    let mut cfg = Config::default();
    cfg.maneuver.duration_s = Some(1.0);
    cfg
}

#[test]
fn scan_rows_equal_single_runs_of_the_same_parameters() {
    let out = tmp("rows");
    let (code, _, err) = scan(&[
        "--inertance",
        "0:3000:4",
        "--topology",
        "passive,L4,L6",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let (header, body) = rows(&out.join("scan.csv"));
    assert_eq!(body.len(), 12, "3 topologies × 4 inertances");
    let cfg = one_second();
    for row in &body {
        let b: f64 = row[column(&header, "bf")].parse().unwrap();
        assert_eq!(row[column(&header, "br")], row[column(&header, "bf")]);
        let want = reference(&cfg, &row[0], &[("bf", b), ("br", b)], &[cfg.road.seed]);
        for (k, (name, _)) in isdlab::engine::metrics::METRIC_NAMES.iter().enumerate() {
            let got: f64 = row[column(&header, name)].parse().unwrap();
            assert_eq!(got, want[0][k], "{} b={b} {name}", row[0]);
        }
        assert_eq!(row[column(&header, "diverged")], "0");
    }
    // A point of the scan is exactly `isdlab simulate` with those values.
    let (code, json, err) = isdlab(&[
        "simulate",
        "--topology",
        "L4",
        "--params",
        "bf=2000,br=2000",
        "--duration",
        "1",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let row = body
        .iter()
        .find(|r| r[0] == "L4" && r[column(&header, "bf")] == "2000")
        .expect("L4 at 2000 kg");
    let got: f64 = row[column(&header, "body_acc_rms")].parse().unwrap();
    assert_eq!(got, v["metrics"]["body_acc_rms"].as_f64().unwrap());
    // The sweep's plots: one per metric, a valid PNG of the expected size.
    for (name, _) in isdlab::engine::metrics::METRIC_NAMES {
        let png = std::fs::read(out.join(format!("{name}.png"))).expect("plot");
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{name}.png signature");
        let w = u32::from_be_bytes(png[16..20].try_into().unwrap());
        let h = u32::from_be_bytes(png[20..24].try_into().unwrap());
        // The metric and its change against passive side by side; the
        // final speed (not lower-is-better) alone.
        let size = if name == "final_speed" {
            (860, 420)
        } else {
            (1480, 420)
        };
        assert_eq!((w, h), size, "{name}.png size");
    }
    let json: serde_json::Value = serde_json::from_str(&read(&out.join("scan.json"))).unwrap();
    assert_eq!(json["points"], 12);
    assert!(json["summary"]["topologies"]["L4"]["body_acc_rms"]["best"].is_number());
    assert!(!out.join("scan.progress.json").exists());
    assert!(!out.join("scan.csv.partial").exists());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn shards_merge_to_exactly_the_unsharded_scan() {
    let whole = tmp("whole");
    let args = [
        "--grid",
        "bf=0:2000:3,cf=1000:3000:3",
        "--topology",
        "L4,L5",
        "--roads",
        "2",
    ];
    let mut a: Vec<&str> = args.to_vec();
    a.extend(["--out", whole.to_str().unwrap()]);
    assert_eq!(scan(&a).0, 0);
    let mut dirs = Vec::new();
    for i in 1..=4 {
        let d = tmp(&format!("shard{i}"));
        let shard = format!("{i}/4");
        let mut a: Vec<&str> = args.to_vec();
        a.extend(["--shard", &shard, "--out", d.to_str().unwrap()]);
        let (code, _, err) = scan(&a);
        assert_eq!(code, 0, "shard {i}: {err}");
        dirs.push(d);
    }
    let merged = tmp("merged");
    // Any order of the shard directories.
    let mut m = vec!["merge".to_string()];
    for i in [2usize, 0, 3, 1] {
        m.push(dirs[i].display().to_string());
    }
    m.extend(["--out".into(), merged.display().to_string()]);
    let margs: Vec<&str> = m.iter().map(String::as_str).collect();
    let (code, _, err) = isdlab(&margs);
    assert_eq!(code, 0, "{err}");
    for f in ["scan.csv", "samples.csv"] {
        assert_eq!(read(&whole.join(f)), read(&merged.join(f)), "{f}");
    }
    let strip = |p: &Path| {
        let mut v: serde_json::Value = serde_json::from_str(&read(p)).unwrap();
        v["wall_time_s"] = serde_json::Value::Null;
        v
    };
    assert_eq!(
        strip(&whole.join("scan.json")),
        strip(&merged.join("scan.json"))
    );
    // A missing shard, a duplicated one and a shard of another scan are refused.
    let three: Vec<String> = dirs[..3].iter().map(|d| d.display().to_string()).collect();
    let out = tmp("bad-merge");
    let mut a = vec!["merge"];
    a.extend(three.iter().map(String::as_str));
    a.extend(["--out", out.to_str().unwrap()]);
    let (code, _, err) = isdlab(&a);
    assert_eq!(code, 2);
    assert!(err.contains("missing shard(s) 4/4"), "{err}");
    let dup = [
        dirs[0].to_str().unwrap(),
        dirs[0].to_str().unwrap(),
        dirs[1].to_str().unwrap(),
    ];
    let mut a = vec!["merge"];
    a.extend(dup);
    a.extend(["--out", out.to_str().unwrap()]);
    let (code, _, err) = isdlab(&a);
    assert_eq!(code, 2);
    assert!(err.contains("given twice"), "{err}");
    let other = tmp("other");
    let (code, _, _) = scan(&[
        "--grid",
        "bf=0:2000:3,cf=1000:3000:3",
        "--topology",
        "L4,L5",
        "--roads",
        "2",
        "--speed",
        "18",
        "--shard",
        "4/4",
        "--out",
        other.to_str().unwrap(),
    ]);
    assert_eq!(code, 0);
    let mut a = vec!["merge"];
    a.extend(three.iter().map(String::as_str));
    a.extend([other.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let (code, _, err) = isdlab(&a);
    assert_eq!(code, 2);
    assert!(err.contains("belongs to another scan"), "{err}");
    assert!(
        !out.join("scan.csv").exists(),
        "a refused merge writes nothing"
    );
    for d in dirs.iter().chain([&whole, &merged, &other, &out]) {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn monte_carlo_statistics_equal_those_of_separate_runs() {
    let out = tmp("mc");
    let (code, _, err) = scan(&[
        "--inertance",
        "500:500:1",
        "--topology",
        "L6",
        "--roads",
        "5",
        "--road-seed",
        "11",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let cfg = one_second();
    let seeds: Vec<u64> = (11..16).collect();
    let runs = reference(&cfg, "L6", &[("bf", 500.0), ("br", 500.0)], &seeds);
    let (header, body) = rows(&out.join("scan.csv"));
    assert_eq!(body.len(), 1);
    for (k, (name, _)) in isdlab::engine::metrics::METRIC_NAMES.iter().enumerate() {
        let v: Vec<f64> = runs.iter().map(|r| r[k]).collect();
        let mean = v.iter().sum::<f64>() / 5.0;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 4.0).sqrt();
        let got_mean: f64 = body[0][column(&header, &format!("{name}_mean"))]
            .parse()
            .unwrap();
        let got_sd: f64 = body[0][column(&header, &format!("{name}_sd"))]
            .parse()
            .unwrap();
        let hi: f64 = body[0][column(&header, &format!("{name}_ci95_high"))]
            .parse()
            .unwrap();
        assert!(
            (got_mean - mean).abs() <= 1e-12 * mean.abs(),
            "{name} mean {got_mean} vs {mean}"
        );
        assert!(
            (got_sd - sd).abs() <= 1e-9 * sd.abs().max(1e-300),
            "{name} sd {got_sd} vs {sd}"
        );
        // t(0.975, 4) = 2.776.
        let half = 2.776 * sd / 5f64.sqrt();
        assert!(
            (hi - mean - half).abs() <= 1e-9 * half.max(1e-300),
            "{name} CI"
        );
    }
    assert_eq!(body[0][column(&header, "realisations")], "5");
    let (sh, samples) = rows(&out.join("samples.csv"));
    assert_eq!(samples.len(), 5);
    for (r, row) in samples.iter().enumerate() {
        assert_eq!(row[column(&sh, "road_seed")], (11 + r).to_string());
        let got: f64 = row[column(&sh, "body_acc_rms")].parse().unwrap();
        assert_eq!(got, runs[r][0]);
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn perturbation_draws_are_reproducible_by_seed() {
    let draws = |seed: &str, name: &str| {
        let out = tmp(name);
        let (code, _, err) = scan(&[
            "--inertance",
            "0:1000:2",
            "--topology",
            "L4",
            "--roads",
            "3",
            "--perturb",
            "vehicle.sprung_mass=normal:1410:70",
            "--perturb",
            "vehicle.h1=uniform:0.45:0.55",
            "--perturb-seed",
            seed,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
        let (h, rows) = rows(&out.join("samples.csv"));
        let _ = std::fs::remove_dir_all(&out);
        let (m, k) = (column(&h, "vehicle.sprung_mass"), column(&h, "vehicle.h1"));
        rows.iter()
            .map(|r| {
                (
                    r[column(&h, "realisation")].clone(),
                    r[m].clone(),
                    r[k].clone(),
                    r[column(&h, "body_acc_rms")].clone(),
                )
            })
            .collect::<Vec<_>>()
    };
    let a = draws("5", "p1");
    let b = draws("5", "p2");
    let c = draws("6", "p3");
    assert_eq!(a, b, "same seed, same draws and results");
    assert_ne!(
        a.iter().map(|r| &r.1).collect::<Vec<_>>(),
        c.iter().map(|r| &r.1).collect::<Vec<_>>()
    );
    // The draws of a realisation are common to every parameter set (paired).
    assert_eq!(a.len(), 6);
    for r in 0..3 {
        assert_eq!(a[r].1, a[r + 3].1);
        assert_eq!(a[r].2, a[r + 3].2);
    }
    for row in &a {
        let h: f64 = row.2.parse().unwrap();
        assert!((0.45..=0.55).contains(&h), "{h}");
    }
}

#[test]
fn a_killed_scan_resumes_to_the_bytes_of_an_uninterrupted_one() {
    let args = [
        "--grid",
        "cf=500:4000:120",
        "--topology",
        "L4",
        "--roads",
        "2",
        "--batch",
        "8",
        "--threads",
        "1",
    ];
    let whole = tmp("uninterrupted");
    let mut a: Vec<&str> = args.to_vec();
    a.extend(["--out", whole.to_str().unwrap()]);
    assert_eq!(scan(&a).0, 0);
    // SIGKILL at several points of the run, each resumed.
    let mut killed_at = Vec::new();
    let mut out = tmp("killed");
    for (k, kill_at) in [8u64, 40, 96].into_iter().enumerate() {
        out = tmp(&format!("killed-{k}"));
        let mut child = Command::new(env!("CARGO_BIN_EXE_isdlab"))
            .args(["scan", "--backend", "cpu", "--quiet", "--duration", "1"])
            .args(args)
            .args(["--out", out.to_str().unwrap()])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("spawn");
        let progress = out.join("scan.progress.json");
        let started = std::time::Instant::now();
        let mut next = 0;
        loop {
            if let Ok(text) = std::fs::read_to_string(&progress) {
                next = serde_json::from_str::<serde_json::Value>(&text)
                    .ok()
                    .and_then(|v| v["next_point"].as_u64())
                    .unwrap_or(next);
                if next >= kill_at {
                    break;
                }
            }
            if child.try_wait().ok().flatten().is_some() || started.elapsed().as_secs() > 60 {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        let _ = child.kill();
        let _ = child.wait();
        if !out.join("scan.progress.json").exists() || out.join("scan.json").exists() {
            continue; // finished before the kill
        }
        let mut a: Vec<&str> = args.to_vec();
        a.extend(["--out", out.to_str().unwrap(), "--resume"]);
        let (code, _, err) = scan(&a);
        assert_eq!(code, 0, "{err}");
        for f in ["scan.csv", "samples.csv"] {
            assert_eq!(
                read(&whole.join(f)),
                read(&out.join(f)),
                "kill at {next}: {f}"
            );
        }
        let debris: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().to_string())
            .filter(|n| n.contains(".tmp") || n.ends_with(".partial") || n == "scan.progress.json")
            .collect();
        assert!(debris.is_empty(), "kill at {next}: left behind {debris:?}");
        killed_at.push(next);
        if k < 2 {
            let _ = std::fs::remove_dir_all(&out);
        }
    }
    assert!(
        !killed_at.is_empty(),
        "the scan finished before it could be killed"
    );
    println!("scan killed at points {killed_at:?}, each resumed to the same bytes");
    let mut a: Vec<&str> = args.to_vec();
    a.extend(["--out", out.to_str().unwrap(), "--resume"]);
    // Resuming a finished scan does nothing; resuming with other settings is refused.
    let (code, stdout, _) = scan(&a);
    assert_eq!(code, 0);
    assert!(stdout.contains("already complete"), "{stdout}");
    let fresh = tmp("fresh");
    let (code, _, err) = scan(&[
        "--grid",
        "cf=500:4000:12",
        "--resume",
        "--out",
        fresh.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("no unfinished scan"), "{err}");
    for d in [&whole, &out, &fresh] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn bad_scan_input_is_an_error_naming_the_flag() {
    let out = tmp("bad");
    let o = out.to_str().unwrap();
    let csv = out.with_extension("csv");
    std::fs::write(&csv, "bf,zz\n1,2\n").unwrap();
    for (args, needle) in [
        (vec!["--out", o], "give one of --inertance"),
        (vec!["--inertance", "0:1", "--out", o], "--inertance"),
        (
            vec!["--inertance", "0:10:3", "--grid", "bf=0:1:2", "--out", o],
            "only one of",
        ),
        (
            vec!["--grid", "qq=0:1:2", "--out", o],
            "unknown parameter 'qq'",
        ),
        (
            vec!["--inertance", "0:10:3", "--shard", "5/4", "--out", o],
            "--shard",
        ),
        (
            vec!["--inertance", "0:10:3", "--roads", "0", "--out", o],
            "--roads",
        ),
        (
            vec!["--inertance", "0:10:3", "--topology", "L9", "--out", o],
            "--topology L9",
        ),
        (
            vec![
                "--inertance",
                "0:10:3",
                "--perturb",
                "vehicle.nope=normal:1:1",
                "--out",
                o,
            ],
            "vehicle.nope",
        ),
        (
            vec![
                "--inertance",
                "0:10:3",
                "--perturb",
                "vehicle.h1=uniform:0.45:0.55",
                "--out",
                o,
            ],
            "add --roads R",
        ),
        (
            vec!["--inertance", "0:10:3", "--batch", "0", "--out", o],
            "--batch",
        ),
        (
            vec!["--points", csv.to_str().unwrap(), "--out", o],
            "'zz' is not a parameter",
        ),
        (
            vec!["--inertance", "0:10:3", "--dt", "0", "--out", o],
            "integrator.dt",
        ),
    ] {
        let (code, _, err) = scan(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    let _ = std::fs::remove_file(&csv);
}

#[test]
fn a_points_file_evaluates_each_row_on_each_topology() {
    let out = tmp("points");
    let csv = out.with_extension("csv");
    std::fs::write(&csv, "cf,bf\n1500,0\n2500,800\n").unwrap();
    let (code, _, err) = scan(&[
        "--points",
        csv.to_str().unwrap(),
        "--topology",
        "L4,passive",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let (h, body) = rows(&out.join("scan.csv"));
    assert_eq!(&h[..3], ["topology", "cf", "bf"]);
    assert_eq!(body.len(), 4);
    let cfg = one_second();
    let want = reference(&cfg, "L4", &[("cf", 2500.0), ("bf", 800.0)], &[1]);
    let got: f64 = body[1][column(&h, "sws_rms")].parse().unwrap();
    assert_eq!((body[1][0].as_str(), got), ("L4", want[0][3]));
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_file(&csv);
}

#[test]
fn the_slurm_script_runs_the_shards_and_names_the_merge() {
    let out = tmp("slurm-script");
    let (code, script, err) = isdlab(&[
        "slurm-script",
        "--shards",
        "4",
        "--out",
        out.to_str().unwrap(),
        "--time",
        "00:10:00",
        "--",
        "--inertance",
        "0:5000:51",
        "--backend",
        "cpu",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(script.starts_with("#!/bin/bash\n"));
    assert!(script.contains("#SBATCH --array=1-4\n"), "{script}");
    assert!(script.contains("#SBATCH --time=00:10:00\n"));
    assert!(
        script.contains("--shard \"${SLURM_ARRAY_TASK_ID}/4\""),
        "{script}"
    );
    assert!(script.contains(" merge "), "{script}");
    // One backend, written once; the cpu tasks take the task's CPUs.
    assert_eq!(
        script.matches("--backend").count(),
        2,
        "the comment and the command: {script}"
    );
    assert!(script.contains("--backend cpu"), "{script}");
    assert!(
        script.contains("${SLURM_CPUS_PER_TASK:+--threads \"$SLURM_CPUS_PER_TASK\"}"),
        "{script}"
    );
    // Without --backend the script still names it (cpu, every command's
    // default), so no task decides for itself.
    let (code, script, err) = isdlab(&[
        "slurm-script",
        "--shards",
        "2",
        "--out",
        out.to_str().unwrap(),
        "--isdlab",
        env!("CARGO_BIN_EXE_isdlab"),
        "--",
        "--inertance",
        "0:5000:3",
        "--topology",
        "L4",
        "--duration",
        "0.2",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(script.contains("--backend cpu"), "{script}");
    // A task requeued after it finished does not compute its shard again.
    let job = out.join("job.sh");
    std::fs::write(&job, &script).unwrap();
    let task = || {
        let status = std::process::Command::new("bash")
            .arg(&job)
            .env("SLURM_ARRAY_TASK_ID", "1")
            .env_remove("SLURM_CPUS_PER_TASK")
            .status()
            .expect("bash");
        assert!(status.success());
    };
    task();
    let csv = out.join("shard-1").join("scan.csv");
    let first = std::fs::metadata(&csv)
        .and_then(|m| m.modified())
        .expect("scan.csv");
    std::thread::sleep(std::time::Duration::from_millis(20));
    task();
    let again = std::fs::metadata(&csv)
        .and_then(|m| m.modified())
        .expect("scan.csv");
    assert_eq!(first, again, "the finished shard was computed again");
    // The scan's arguments are checked before a script is written.
    let script = |extra: &[&'static str]| {
        let mut a = vec!["slurm-script", "--shards", "4", "--out", "x", "--"];
        a.extend_from_slice(extra);
        a
    };
    for (args, needle) in [
        (script(&["--grid", "zz=0:1:2"]), "unknown parameter 'zz'"),
        (
            script(&["--inertance", "0:1:2", "--backend", "tpu"]),
            "the scan's arguments: invalid value 'tpu' for '--backend <BACKEND>' [possible values: cpu, gpu, auto]",
        ),
        (
            script(&["--inertance", "0:1:2", "--shard", "1/2"]),
            "--shard is set by the script",
        ),
    ] {
        assert_bad_input(&args, needle);
    }
}

#[test]
fn simulate_reports_monte_carlo_statistics_a_comparison_and_plots() {
    let out = tmp("simulate");
    let (code, json, err) = isdlab(&[
        "simulate",
        "--topology",
        "L6",
        "--duration",
        "1",
        "--roads",
        "3",
        "--road-seed",
        "4",
        "--compare",
        "passive",
        "--out",
        out.to_str().unwrap(),
        "--every",
        "5",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let cfg = one_second();
    let runs = reference(&cfg, "L6", &[], &[4, 5, 6]);
    for (k, (name, _)) in isdlab::engine::metrics::METRIC_NAMES.iter().enumerate() {
        let mean = (runs[0][k] + runs[1][k] + runs[2][k]) / 3.0;
        let got = v["monte_carlo"]["mean"][name].as_f64().unwrap();
        assert!(
            (got - mean).abs() <= 1e-12 * mean.abs().max(1e-300),
            "{name}: {got} vs {mean}"
        );
        // "metrics" stays the nominal run: the first road.
        assert_eq!(v["metrics"][name].as_f64().unwrap(), runs[0][k], "{name}");
    }
    let passive = reference(&cfg, "passive", &[], &[4]);
    assert_eq!(v["compare"]["topology"], "passive");
    assert_eq!(
        v["compare"]["metrics"]["body_acc_rms"].as_f64().unwrap(),
        passive[0][0]
    );
    let samples = read(&out.join("samples.csv"));
    assert_eq!(samples.lines().count(), 4, "header and three realisations");
    for (name, size) in [("timeseries.png", (1480, 1180)), ("psd.png", (2100, 420))] {
        let png = std::fs::read(out.join(name)).expect("plot");
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{name}");
        let w = u32::from_be_bytes(png[16..20].try_into().unwrap());
        let h = u32::from_be_bytes(png[20..24].try_into().unwrap());
        assert_eq!((w, h), size, "{name}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_perturbed_suspension_value_reaches_the_lanes() {
    let out = tmp("perturb-suspension");
    let (code, _, err) = scan(&[
        "--inertance",
        "400:400:1",
        "--topology",
        "L6",
        "--roads",
        "3",
        "--perturb",
        "suspension.cf=uniform:1000:3000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let (h, rows) = rows(&out.join("samples.csv"));
    let cfg = one_second();
    for row in &rows {
        let cf: f64 = row[column(&h, "suspension.cf")].parse().unwrap();
        let seed: u64 = row[column(&h, "road_seed")].parse().unwrap();
        let want = reference(
            &cfg,
            "L6",
            &[("cf", cf), ("bf", 400.0), ("br", 400.0)],
            &[seed],
        );
        let got: f64 = row[column(&h, "body_acc_rms")].parse().unwrap();
        assert_eq!(got, want[0][0], "cf {cf} seed {seed}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn resuming_another_shard_into_a_finished_shard_is_refused() {
    let out = tmp("shard-resume");
    let args = ["--inertance", "0:1000:4", "--topology", "L4"];
    let mut a: Vec<&str> = args.to_vec();
    a.extend(["--shard", "1/2", "--out", out.to_str().unwrap()]);
    assert_eq!(scan(&a).0, 0);
    let before = read(&out.join("scan.csv"));
    let mut a: Vec<&str> = args.to_vec();
    a.extend(["--shard", "2/2", "--resume", "--out", out.to_str().unwrap()]);
    let (code, _, err) = scan(&a);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no unfinished scan"), "{err}");
    assert_eq!(
        read(&out.join("scan.csv")),
        before,
        "the finished shard is untouched"
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_hostile_value_in_the_slurm_script_reaches_the_task_as_text_and_runs_nothing() {
    let out = tmp("slurm-hostile");
    std::fs::create_dir_all(&out).unwrap();
    let pwned = out.join("pwned");
    // A points file whose name holds quotes, a command substitution, a
    // separator and a space: valid for the tasks, text for the shell.
    let file = out.join("a b'$(touch pwned);\"`touch pwned`\".csv");
    std::fs::write(&file, "bf,br\n100,100\n200,200\n").unwrap();
    let name = file.to_str().unwrap().to_string();
    let script = out.join("run.sh");
    let (code, _, err) = isdlab(&[
        "slurm-script",
        "--shards",
        "2",
        "--out",
        out.to_str().unwrap(),
        "--isdlab",
        "/bin/echo",
        "--job-name",
        "study-1.b+c",
        "--partition",
        "short,long",
        "--time",
        "1-12:30:00",
        "--cpus-per-task",
        "4",
        "--max-parallel",
        "2",
        "--write",
        script.to_str().unwrap(),
        "--",
        "--points",
        &name,
        "--topology",
        "L4",
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&script).unwrap();
    for line in [
        "#SBATCH --job-name=study-1.b+c\n",
        "#SBATCH --partition=short,long\n",
        "#SBATCH --time=1-12:30:00\n",
        "#SBATCH --cpus-per-task=4\n",
        "#SBATCH --array=1-2%2\n",
    ] {
        assert!(text.contains(line), "{line}: {text}");
    }
    // The task, run as Slurm would run it (its binary here echoes its
    // arguments).
    let task = Command::new("bash")
        .arg(&script)
        .current_dir(&out)
        .env("SLURM_ARRAY_TASK_ID", "1")
        .env("SLURM_CPUS_PER_TASK", "4")
        .output()
        .expect("bash");
    assert!(
        task.status.success(),
        "{}",
        String::from_utf8_lossy(&task.stderr)
    );
    let echoed = String::from_utf8_lossy(&task.stdout);
    assert!(echoed.contains(&format!("--points {name} ")), "{echoed}");
    assert!(
        !pwned.exists(),
        "the script ran text of a value as a command"
    );
    let _ = std::fs::remove_dir_all(&out);
}
