//! The command-line contract: JSON fields, exit statuses, output files.

mod common;
use common::{assert_bad_input, isdlab};

use serde_json::Value;

fn json(args: &[&str]) -> Value {
    let (code, stdout, stderr) = isdlab(args);
    assert_eq!(code, 0, "isdlab {args:?} failed: {stderr}");
    serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("not JSON ({e}): {stdout}"))
}

#[test]
fn simulate_json_has_the_contract_fields() {
    let v = json(&["simulate", "--json", "--duration", "1.0"]);
    assert_eq!(v["topology"], "passive");
    assert_eq!(v["maneuver"], "step-steer-brake");
    assert_eq!(v["backend"], "cpu");
    assert_eq!(v["road_seed"], 1);
    assert_eq!(v["diverged"], false);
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
        let x = v["metrics"][name]
            .as_f64()
            .unwrap_or_else(|| panic!("metric {name} missing"));
        assert!(x.is_finite() && x >= 0.0, "{name} = {x}");
    }
    // Braking from 20 m/s for 0.5 s at about 4 m/s² (with the 0.2 s ramp).
    let u = v["metrics"]["final_speed"].as_f64().unwrap();
    assert!((17.5..19.6).contains(&u), "final speed {u}");
}

#[test]
fn no_arguments_runs_the_default_simulation_table() {
    let (code, stdout, stderr) = isdlab(&[]);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains("body_acc_rms") && stdout.contains("final_speed"),
        "{stdout}"
    );
    let (code2, stdout2, _) = isdlab(&["simulate"]);
    assert_eq!(code2, 0);
    // Same run, same numbers (the wall-time line differs).
    let strip = |s: &str| {
        s.lines()
            .filter(|l| !l.starts_with("wall time"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(strip(&stdout), strip(&stdout2));
}

#[test]
fn topology_json_prints_the_admittance_coefficients() {
    let v = json(&[
        "topology",
        "L4",
        "--params",
        "K=20000,k=10000,c=1000,b=300",
        "--json",
    ]);
    assert_eq!(v["name"], "L4");
    assert_eq!(v["expression"], "K | b - (k | c)");
    let num: Vec<f64> = v["numerator"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let den: Vec<f64> = v["denominator"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    // Paper eq. 22: (bc s³ + b(K+k) s² + cK s + Kk) / (b s³ + c s² + k s)
    let (kk, k, c, b) = (20000.0, 10000.0, 1000.0, 300.0);
    let want_num = [b * c, b * (kk + k), c * kk, kk * k];
    let want_den = [b, c, k, 0.0];
    assert_eq!(num.len(), 4);
    assert_eq!(den.len(), 4);
    for (a, w) in num.iter().zip(want_num).chain(den.iter().zip(want_den)) {
        assert!((a - w).abs() <= 1e-12 * w.abs().max(1.0), "{a} vs {w}");
    }
}

#[test]
fn topology_accepts_a_user_expression_and_defaults() {
    let v = json(&["topology", "K|c", "--json"]);
    let num: Vec<f64> = v["numerator"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(num, vec![1800.0, 25000.0]);
    let v = json(&["topology", "K | (k - c) | b - k", "--json"]);
    assert!(v["denominator"].as_array().unwrap().len() >= 3);
}

#[test]
fn bad_parameters_exit_with_status_2_and_name_the_problem() {
    for (args, needle) in [
        (vec!["simulate", "--params", "kq=5"], "kq"),
        (vec!["simulate", "--params", "cf=-3"], "cf"),
        (vec!["simulate", "--params", "bf=nan"], "bf"),
        (vec!["simulate", "--params", "kf=inf"], "kf"),
        (vec!["simulate", "--maneuver", "slalom"], "slalom"),
        (vec!["simulate", "--road-class", "Z"], "Z"),
        (vec!["simulate", "--dt", "0.5"], "integrator.dt"),
        (vec!["simulate", "--topology", "K | x"], "position"),
        (
            vec!["simulate", "--config", "/nonexistent/isdlab.toml"],
            "/nonexistent/isdlab.toml",
        ),
        (vec!["topology", "L4", "--params", "z=1"], "z"),
        (vec!["topology", "L9"], "L9"),
    ] {
        assert_bad_input(&args, needle);
    }
}

#[test]
fn an_element_the_network_lacks_is_accepted_and_ignored() {
    let a = json(&[
        "simulate",
        "--json",
        "--duration",
        "1",
        "--topology",
        "passive",
    ]);
    let b = json(&[
        "simulate",
        "--json",
        "--duration",
        "1",
        "--topology",
        "passive",
        "--params",
        "bf=4000,kf=100",
    ]);
    assert_eq!(a["metrics"], b["metrics"]);
}

#[test]
fn out_dir_gets_timeseries_and_metrics_files() {
    let dir = std::env::temp_dir().join(format!("isdlab-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_string_lossy().to_string();
    let (code, _, stderr) = isdlab(&[
        "simulate",
        "--duration",
        "0.5",
        "--topology",
        "L4",
        "--out",
        &d,
    ]);
    assert_eq!(code, 0, "{stderr}");
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for col in [
        "time_s",
        "heave_m",
        "roll_rad",
        "z_u_fl_m",
        "omega_rr_radps",
        "body_acc_mps2",
        "dtl_fl_kN",
        "ltr",
    ] {
        assert!(header.split(',').any(|h| h == col), "missing column {col}");
    }
    assert_eq!(
        csv.lines().count(),
        1 + 501,
        "header + one row per step including t = 0"
    );
    let psd = std::fs::read_to_string(dir.join("psd.csv")).unwrap();
    assert!(psd.starts_with("freq_hz,body_acc_psd"));
    let last_freq: f64 = psd
        .lines()
        .last()
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    // 0.5 s at 1 kHz: 128-sample segments, 7.8 Hz resolution, rows up to 15 Hz.
    assert!(
        last_freq <= 15.0 && last_freq > 7.0,
        "PSD up to 15 Hz: {last_freq}"
    );
    let m: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["topology"], "L4");
    // The metric is the RMS of the trace written beside it (every step,
    // t = 0 included): the same number to rounding.
    let column = header
        .split(',')
        .position(|h| h == "body_acc_mps2")
        .unwrap();
    let acc: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(column).unwrap().parse().unwrap())
        .collect();
    let rms = (acc.iter().map(|a| a * a).sum::<f64>() / acc.len() as f64).sqrt();
    let reported = m["metrics"]["body_acc_rms"].as_f64().unwrap();
    assert!(
        rms > 0.0 && (reported - rms).abs() <= 1e-12 * rms,
        "{reported} against {rms}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_config_file_overrides_defaults() {
    let dir = std::env::temp_dir().join(format!("isdlab-cfg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.toml");
    std::fs::write(&path, "topology = \"L2\"\n[maneuver]\nkind = \"straight\"\nspeed = 15.0\nduration_s = 1.0\n[road]\nclass = \"C\"\n").unwrap();
    let v = json(&["simulate", "--json", "--config", &path.to_string_lossy()]);
    assert_eq!(v["topology"], "L2");
    assert_eq!(v["maneuver"], "straight");
    assert_eq!(v["road_class"], "C");
    let u = v["metrics"]["final_speed"].as_f64().unwrap();
    assert!((u - 15.0).abs() < 0.01, "{u}");
    std::fs::write(&path, "[vehicle]\nsprung_mas = 1400\n").unwrap();
    let (code, _, stderr) = isdlab(&["simulate", "--config", &path.to_string_lossy()]);
    assert_eq!(code, 2);
    assert!(stderr.contains("sprung_mas"), "{stderr}");
    std::fs::write(&path, "[vehicle]\nsprung_mass = -1400\n").unwrap();
    let (code, _, stderr) = isdlab(&["simulate", "--config", &path.to_string_lossy()]);
    assert_eq!(code, 2);
    assert!(stderr.contains("vehicle.sprung_mass"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn optimize_writes_every_result_file_with_the_contract_columns() {
    let dir = std::env::temp_dir().join(format!("isdlab-opt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_string_lossy().to_string();
    let (code, stdout, stderr) = isdlab(&[
        "optimize",
        "--problem",
        "bnh",
        "--pop",
        "20",
        "--gens",
        "6",
        "--seed",
        "3",
        "--out",
        &d,
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("120 evaluations"), "{stdout}");
    for f in [
        "pareto.csv",
        "population.csv",
        "history.csv",
        "checkpoint.json",
        "run.json",
        "pareto.png",
        "history.png",
    ] {
        assert!(dir.join(f).exists(), "missing {f}");
    }
    let pareto = std::fs::read_to_string(dir.join("pareto.csv")).unwrap();
    assert_eq!(pareto.lines().next().unwrap(), "x1,x2,f1,f2,cv");
    let hist = std::fs::read_to_string(dir.join("history.csv")).unwrap();
    assert_eq!(
        hist.lines().next().unwrap(),
        "generation,evaluations,feasible,hypervolume"
    );
    assert_eq!(hist.lines().count(), 1 + 6);
    assert!(hist.lines().nth(6).unwrap().starts_with("6,120,"));
    let png = std::fs::read(dir.join("pareto.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // Resume to 10 generations equals a fresh 10-generation run.
    let (code, _, stderr) = isdlab(&[
        "optimize",
        "--problem",
        "bnh",
        "--pop",
        "20",
        "--gens",
        "10",
        "--seed",
        "3",
        "--out",
        &d,
        "--resume",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let dir2 = dir.join("fresh");
    let d2 = dir2.to_string_lossy().to_string();
    let (code, _, _) = isdlab(&[
        "optimize",
        "--problem",
        "bnh",
        "--pop",
        "20",
        "--gens",
        "10",
        "--seed",
        "3",
        "--out",
        &d2,
    ]);
    assert_eq!(code, 0);
    assert_eq!(
        std::fs::read_to_string(dir.join("population.csv")).unwrap(),
        std::fs::read_to_string(dir2.join("population.csv")).unwrap()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn optimize_rejects_bad_settings_with_status_2() {
    let out = std::env::temp_dir()
        .join("isdlab-opt-bad")
        .to_string_lossy()
        .to_string();
    for (args, needle) in [
        (
            vec!["optimize", "--problem", "zdt1", "--pop", "3", "--out", &out],
            "--pop",
        ),
        (
            vec![
                "optimize",
                "--problem",
                "zdt1",
                "--gens",
                "0",
                "--out",
                &out,
            ],
            "--gens",
        ),
        (vec!["optimize", "--problem", "zdt7", "--out", &out], "zdt7"),
        (vec!["optimize", "--out", &out], "--problem"),
    ] {
        let (code, _, stderr) = isdlab(&args);
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    }
}

#[test]
fn optimize_the_suspension_writes_passive_and_metric_columns() {
    let dir = std::env::temp_dir().join(format!("isdlab-opt-susp-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_string_lossy().to_string();
    let cfg = dir.with_extension("toml");
    std::fs::write(&cfg, "[maneuver]\nduration_s = 1.5\n").unwrap();
    let (code, _, stderr) = isdlab(&[
        "optimize",
        "--topology",
        "L4",
        "--pop",
        "8",
        "--gens",
        "2",
        "--backend",
        "cpu",
        "--out",
        &d,
        "--config",
        &cfg.to_string_lossy(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let pareto = std::fs::read_to_string(dir.join("pareto.csv")).unwrap();
    // Every column name once: the objectives, then the other metrics.
    let header = pareto.lines().next().unwrap();
    assert_eq!(
        header,
        "kf,kr,cf,cr,bf,br,body_acc_rms,roll_acc_rms,pitch_acc_rms,cv,dtl_rms,sws_rms,design,params,knee"
    );
    let mut names: Vec<&str> = header.split(',').collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), header.split(',').count(), "{header}");
    let passive: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("passive.json")).unwrap()).unwrap();
    // The passive reference is `simulate --topology passive` of the same
    // configuration, bit for bit.
    let (code, sim, stderr) = isdlab(&[
        "simulate",
        "--topology",
        "passive",
        "--config",
        &cfg.to_string_lossy(),
        "--json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let sim: Value = serde_json::from_str(&sim).unwrap();
    assert_eq!(passive["metrics"], sim["metrics"]);
    // A checkpoint resumes only the problem it was written for.
    let (code, _, stderr) = isdlab(&[
        "optimize",
        "--topology",
        "L4",
        "--pop",
        "8",
        "--gens",
        "3",
        "--backend",
        "cpu",
        "--out",
        &d,
        "--config",
        &cfg.to_string_lossy(),
        "--road-seed",
        "2",
        "--resume",
    ]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("another configuration"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_file(&cfg);
}

#[test]
fn bench_json_has_the_contract_fields_and_consistent_rates() {
    let v = json(&[
        "bench",
        "--backend",
        "cpu",
        "--lanes",
        "9,18",
        "--duration",
        "0.05",
        "--repeat",
        "3",
        "--threads",
        "1",
        "--json",
    ]);
    assert!(v["machine"]["cpus"].as_u64().unwrap() >= 1);
    assert!(v["machine"]["cpu_model"].is_string());
    assert!(v["machine"].get("adapter").is_some());
    assert_eq!(v["dt"], 0.001);
    let results = v["results"].as_array().unwrap();
    assert_eq!(results.len(), 2);
    for (r, lanes) in results.iter().zip([9.0, 18.0]) {
        assert_eq!(r["backend"], "cpu");
        assert_eq!(r["lanes"].as_f64().unwrap(), lanes);
        assert_eq!(r["steps"], 50);
        assert_eq!(r["diverged"], 0);
        let wall = r["wall_s"].as_f64().unwrap();
        assert!(wall > 0.0);
        let walls: Vec<f64> = r["walls_s"]
            .as_array()
            .unwrap()
            .iter()
            .map(|w| w.as_f64().unwrap())
            .collect();
        assert_eq!(walls.len(), 3);
        let mut sorted = walls.clone();
        sorted.sort_by(|a, b| a.total_cmp(b));
        assert_eq!(wall, sorted[1], "the median of the repetitions");
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs();
        assert!(close(
            r["lane_steps_per_s"].as_f64().unwrap(),
            lanes * 50.0 / wall
        ));
        let lsps = r["lane_seconds_per_s"].as_f64().unwrap();
        assert!(close(lsps, lanes * 0.05 / wall));
        assert_eq!(r["cores"], 1);
        assert!(close(r["per_core"].as_f64().unwrap(), lsps));
    }
    assert!(v["ratio_gpu_cpu"].as_object().unwrap().is_empty());
}

#[test]
fn bench_rejects_out_of_range_options_with_status_2() {
    for (args, needle) in [
        (vec!["bench", "--threads", "0"], "--threads"),
        (vec!["bench", "--threads", "100000"], "--threads"),
        (vec!["bench", "--lanes", ""], "--lanes"),
        (vec!["bench", "--lanes", "0"], "--lanes"),
        (vec!["bench", "--lanes", "64,,128"], "--lanes"),
        (vec!["bench", "--repeat", "0"], "--repeat"),
        (vec!["bench", "--backend", "tpu"], "tpu"),
        (vec!["bench", "--maneuver", "slalom"], "slalom"),
        (vec!["bench", "--duration=-1"], "duration"),
    ] {
        assert_bad_input(&args, needle);
    }
}

#[test]
fn the_study_knobs_reach_the_run_and_bad_values_name_their_field() {
    let j = json(&[
        "simulate",
        "--road-frame",
        "time",
        "--fade-in",
        "0",
        "--gd-n0",
        "1e-4",
        "--metrics-start",
        "0.5",
        "--geometric-load-transfer",
        "false",
        "--duration",
        "1",
        "--json",
    ]);
    assert_eq!(j["road_frame"], "time");
    assert_eq!(j["road_gd_n0"], 1e-4);
    assert_eq!(j["geometric_load_transfer"], false);
    assert_eq!(j["metrics_start_s"], 0.5);
    // The same run from configs/liu2023.toml equals its flags.
    let f = json(&["simulate", "--config", "configs/liu2023.toml", "--json"]);
    assert_eq!(f["road_frame"], "time");
    assert_eq!(f["geometric_load_transfer"], false);
    assert_bad_input(&["simulate", "--road-frame", "space"], "frame");
    assert_bad_input(&["simulate", "--fade-in", "-1"], "fade_in_m");
    assert_bad_input(&["simulate", "--gd-n0", "0"], "gd_n0");
    assert_bad_input(
        &["simulate", "--road-class", "none", "--gd-n0", "1e-4"],
        "gd_n0",
    );
    assert_bad_input(&["simulate", "--metrics-start", "4"], "metrics.start_s");
    assert_bad_input(&["simulate", "--metrics-start", "NaN"], "metrics.start_s");
    assert_bad_input(
        &[
            "optimize",
            "--topology",
            "L4",
            "--out",
            "/tmp/isdlab-never",
            "--metrics-start",
            "-1",
        ],
        "metrics.start_s",
    );
}

#[cfg(unix)]
#[test]
fn a_closed_stdout_ends_isdlab_quietly_as_it_ends_a_unix_tool() {
    use std::io::Read;
    // 263 kB of listing: far more than a pipe holds, so isdlab is still
    // writing when its reader goes away (`| head -c 1`).
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_isdlab"))
        .args(["networks", "--elements", "b=2,k=3,c=2", "--max", "100000"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 1];
    child.stdout.take().unwrap().read_exact(&mut first).unwrap();
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.is_empty(), "no message, no panic: {stderr}");
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(
        out.status.signal(),
        Some(13),
        "ended by SIGPIPE: {:?}",
        out.status
    );
}

/// `| head -1` on every command that prints: the reader takes one line and
/// goes away. isdlab ends as a Unix filter does, never with a panic: exit
/// status 0 when it had written everything before the reader left, or
/// killed by SIGPIPE (the shell's 141) while still writing.
#[test]
fn head_1_on_every_printing_command_ends_quietly() {
    use std::io::BufRead;
    use std::os::unix::process::ExitStatusExt;
    let dir = std::env::temp_dir().join(format!("isdlab-head-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (scan, opt) = (dir.join("scan"), dir.join("opt"));
    let (scan, opt) = (scan.to_string_lossy(), opt.to_string_lossy());
    let cases: Vec<Vec<&str>> = vec![
        vec!["networks", "--elements", "b=2,k=2,c=2"],
        vec!["topology", "L4"],
        vec!["simulate", "--json", "--duration", "0.2"],
        vec!["config"],
        common::small_scan(&scan, &[]),
        vec![
            "optimize",
            "--problem",
            "zdt1",
            "--pop",
            "8",
            "--gens",
            "2",
            "--out",
            &opt,
        ],
    ];
    for args in &cases {
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_isdlab"))
            .args(args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut line = String::new();
        std::io::BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        assert!(!line.is_empty(), "{args:?}: printed nothing");
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            !stderr.contains("panicked") && !stderr.contains("error"),
            "{args:?}: {stderr}"
        );
        assert!(
            out.status.success() || out.status.signal() == Some(13),
            "{args:?}: {:?} {stderr}",
            out.status
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A full stdout (`> /dev/full`) is an error naming stdout, exit status 1,
/// on every kind of output: results, tables, JSON, clap's own --help.
#[test]
fn a_full_stdout_is_an_error_naming_stdout() {
    if !std::path::Path::new("/dev/full").exists() {
        eprintln!("SKIPPED: no /dev/full on this system");
        return;
    }
    for args in [
        vec!["simulate", "--json", "--duration", "0.2"],
        vec!["config"],
        vec!["topology", "L4"],
        vec!["networks", "--elements", "b=1,k=1,c=1"],
        vec!["--help"],
        vec!["--version"],
    ] {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_isdlab"))
            .args(&args)
            .stdout(full)
            .stderr(std::process::Stdio::piped())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains("writing to stdout") && stderr.contains("No space left"),
            "{args:?}: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
}
