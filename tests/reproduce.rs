//! `isdlab reproduce liu2023`'s files, its report and its errors (the
//! study itself: the library's unit tests, src/tests/reproduce.rs).

mod common;
use common::{assert_bad_input, isdlab};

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
