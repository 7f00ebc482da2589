//! What a reader sees: the files and tables of the commands (spectra from
//! the full-rate signal, times as written, no "-0.000000", the config
//! named, no stale files of an earlier run). The plots are checked pixel by
//! pixel in the library's own tests (src/tests/plots.rs).

mod common;
use common::isdlab;

use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isdlab-outputs-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn spectra_come_from_the_full_rate_signal_at_a_quarter_hertz() {
    let dir = tmp("psd");
    let mut psd = Vec::new();
    for every in ["1", "10"] {
        let out = dir.join(every);
        let (code, _, err) =
            isdlab(&["simulate", "--every", every, "--out", out.to_str().unwrap()]);
        assert_eq!(code, 0, "{err}");
        psd.push(std::fs::read_to_string(out.join("psd.csv")).expect("psd.csv"));
    }
    assert_eq!(psd[0], psd[1], "--every changes the spectra");
    let freqs: Vec<f64> = psd[0]
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    let df = freqs[1] - freqs[0];
    assert!(df <= 0.25 + 1e-9, "bins {df} Hz apart");
    assert!(*freqs.last().unwrap() >= 14.9, "to 15 Hz");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn tables_and_files_write_numbers_as_people_do() {
    let dir = tmp("numbers");
    let (code, stdout, err) = isdlab(&[
        "simulate",
        "--duration",
        "1.2",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(!stdout.contains("-0.000000"), "{stdout}");
    // The time column: the step index times dt, three decimals at 1 ms.
    let ts = std::fs::read_to_string(dir.join("timeseries.csv")).expect("timeseries.csv");
    let times: Vec<&str> = ts
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(times.len(), 1201);
    assert_eq!(times[1001], "1.001");
    assert!(
        times
            .iter()
            .all(|t| t.split('.').nth(1).is_some_and(|d| d.len() == 3)),
        "{:?}",
        &times[..3]
    );
    // A run from a config file names it and what differs from the defaults.
    let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/liu2023.toml");
    let (code, stdout, err) = isdlab(&["simulate", "--config", cfg.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("config: "), "{stdout}");
    assert!(stdout.contains("road.frame = time"), "{stdout}");
    assert!(
        stdout.contains("vehicle.geometric_load_transfer = false"),
        "{stdout}"
    );
    let (_, plain, _) = isdlab(&["simulate"]);
    assert!(!plain.contains("differs from the defaults"), "{plain}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_new_run_removes_what_an_earlier_run_wrote_and_keeps_the_rest() {
    let dir = tmp("stale");
    let d = dir.to_str().unwrap();
    let grid = [
        "scan",
        "--grid",
        "bf=0:5000:3,br=0:5000:3",
        "--topology",
        "L4,L6",
        "--duration",
        "0.2",
        "--quiet",
        "--out",
        d,
    ];
    let (code, _, err) = isdlab(&grid);
    assert_eq!(code, 0, "{err}");
    assert!(dir.join("body_acc_rms_L4.png").exists());
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    let (code, _, err) = isdlab(&[
        "scan",
        "--inertance",
        "0:5000:3",
        "--topology",
        "L4",
        "--duration",
        "0.2",
        "--quiet",
        "--out",
        d,
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(dir.join("body_acc_rms.png").exists());
    for stale in ["body_acc_rms_L4.png", "sws_rms_L6.png"] {
        assert!(
            !dir.join(stale).exists(),
            "{stale} of the earlier grid is still there"
        );
    }
    assert_eq!(
        std::fs::read_to_string(dir.join("notes.txt")).unwrap(),
        "mine"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The seat's columns of timeseries.csv: its acceleration is the rigid
/// body's at the seat point, recomputed here from the body's own columns,
/// and the RMS of each weighted column over the run is its `aw_*` metric
/// in metrics.json.
#[test]
fn the_seat_columns_give_the_comfort_metrics() {
    let dir = tmp("seat");
    let out = dir.join("run");
    let (code, _, err) = isdlab(&[
        "simulate",
        "--topology",
        "L4",
        "--duration",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(out.join("timeseries.csv")).expect("timeseries.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let col = |name: &str| {
        let k = header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("{name}"));
        rows.iter().map(|r| r[k]).collect::<Vec<f64>>()
    };
    // The default seat (−0.2, 0.37, 0.0) m, vertically:
    // z̈ + (α × r)_z + (ω × (ω × r))_z with ω = (φ̇, θ̇, r), α = (φ̈, θ̈, ṙ).
    let (x, y, z) = (-0.2, 0.37, 0.0);
    let (zdd, thdd, phdd) = (
        col("body_acc_mps2"),
        col("pitch_acc_radps2"),
        col("roll_acc_radps2"),
    );
    let (thd, phd, r) = (
        col("pitch_rate_radps"),
        col("roll_rate_radps"),
        col("yaw_rate_radps"),
    );
    let seat_az = col("seat_az_mps2");
    for k in 0..rows.len() {
        let w = [phd[k], thd[k], r[k]];
        let al = [phdd[k], thdd[k]];
        // (α × r)_z = α_x y − α_y x; (ω × (ω × r))_z = ω_z (ω·r) − z |ω|².
        let dot = w[0] * x + w[1] * y + w[2] * z;
        let norm2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
        let want = zdd[k] + al[0] * y - al[1] * x + w[2] * dot - z * norm2;
        assert!(
            (seat_az[k] - want).abs() <= 1e-9 * (1.0 + want.abs()),
            "row {k}: seat_az {} against {want}",
            seat_az[k]
        );
    }
    let metrics: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("metrics.json")).expect("metrics.json"),
    )
    .unwrap();
    for (column, metric) in [
        ("aw_x_mps2", "aw_x"),
        ("aw_y_mps2", "aw_y"),
        ("aw_z_mps2", "aw_z"),
        ("aw_roll_radps2", "aw_roll"),
        ("aw_pitch_radps2", "aw_pitch"),
        ("aw_yaw_radps2", "aw_yaw"),
    ] {
        let v = col(column);
        let rms = (v.iter().map(|a| a * a).sum::<f64>() / v.len() as f64).sqrt();
        let want = metrics["metrics"][metric].as_f64().expect(metric);
        assert!(
            (rms / want - 1.0).abs() < 1e-12,
            "{metric}: {rms} against {want}"
        );
    }
    // MTVV from the column as ISO 2631-1 §6.3.1 writes it: the running
    // RMS over the last 1 s (1000 samples at 1 ms), linear integration,
    // at every 10th sample (the running RMS's blocks), its largest value.
    let awz = col("aw_z_mps2");
    let mtvv = (0..awz.len())
        .filter(|k| (k + 1) % 10 == 0)
        .map(|k| {
            let from = (k + 1).saturating_sub(1000);
            (awz[from..=k].iter().map(|a| a * a).sum::<f64>() / 1000.0).sqrt()
        })
        .fold(0.0, f64::max);
    let want = metrics["metrics"]["mtvv_z"].as_f64().expect("mtvv_z");
    assert!(
        (mtvv / want - 1.0).abs() < 1e-12,
        "mtvv_z: {mtvv} against {want}"
    );
    assert!(mtvv > metrics["metrics"]["aw_z"].as_f64().unwrap());
    let _ = std::fs::remove_dir_all(&dir);
}
