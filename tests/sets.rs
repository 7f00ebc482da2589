//! Atomic result sets: a run's files replace an earlier run's all
//! together or not at all, on a full disk, across a kill, and after a
//! crash part-way through the renames (the journal that the next isdlab
//! finishes).

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use common::{cut_commit_short, isdlab, merge, snapshot, two_scan_shards, zdt1, SmallDisk};
use isdlab::files::{JOURNAL, LOCK};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isdlab-sets-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A 3-point inertance sweep of `topology` into `out`.
fn sweep(topology: &str, out: &Path, extra: &[&str]) -> (i32, String, String) {
    let mut a = vec![
        "scan",
        "--inertance",
        "0:400:3",
        "--topology",
        topology,
        "--duration",
        "0.5",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    a.extend_from_slice(extra);
    isdlab(&a)
}

/// The same files with the same bytes (a failure names the files, not the bytes).
fn same_files(a: &BTreeMap<String, Vec<u8>>, b: &BTreeMap<String, Vec<u8>>, what: &str) {
    let names = |m: &BTreeMap<String, Vec<u8>>| m.keys().cloned().collect::<Vec<_>>();
    assert_eq!(names(a), names(b), "{what}");
    for (name, bytes) in a {
        assert!(bytes == &b[name], "{what}: {name} differs");
    }
}

#[test]
fn a_rescan_on_a_full_disk_leaves_the_earlier_set_whole_and_resumes_once_there_is_room() {
    let mnt = tmp("disk");
    let Some(disk) = SmallDisk::mount(&mnt, "8m") else {
        eprintln!("SKIPPED (cannot mount a small tmpfs here): the full-disk rescan");
        return;
    };
    let out = mnt.join("scan");
    let (code, _, err) = sweep("L4", &out, &[]);
    assert_eq!(code, 0, "{err}");
    let before = snapshot(&out);
    assert!(
        before.keys().any(|n| n.ends_with(".png")),
        "{:?}",
        before.keys()
    );
    // Room for the new rows and checkpoint, not for the plots.
    disk.fill_leaving(24 << 10);
    let (code, _, err) = sweep("L5", &out, &[]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("No space left"), "{err}");
    let mut after = snapshot(&out);
    for kept in ["scan.csv.partial", "scan.progress.json"] {
        assert!(
            after.remove(kept).is_some(),
            "{kept}: the new run's rows are kept"
        );
    }
    same_files(
        &after,
        &before,
        "the L4 set whole beside the L5 rows, no debris",
    );
    // With room again the new run finishes from its rows.
    std::fs::remove_file(mnt.join("filler")).unwrap();
    let (code, _, err) = sweep("L5", &out, &["--resume"]);
    assert_eq!(code, 0, "{err}");
    let record = isdlab::studies::scan::ScanRecord::read(&out).unwrap();
    assert_eq!(record.topologies[0].name, "L5");
    record.verify(&out).unwrap();
    let now = snapshot(&out);
    assert!(!now.contains_key("scan.csv.partial") && !now.contains_key("scan.progress.json"));
    assert_ne!(now["scan.csv"], before["scan.csv"]);
}

#[test]
fn a_shard_whose_commit_was_cut_short_is_finished_by_the_merge_that_reads_it() {
    let root = tmp("journal");
    let shards = two_scan_shards(&root, "0:500:4");
    let (code, _, err) = merge(&shards, &root.join("reference"));
    assert_eq!(code, 0, "{err}");
    // Shard 2 as a crash after all but its record's rename leaves it.
    let staged = cut_commit_short(&shards[1], "scan.json");
    let (code, _, err) = merge(&shards, &root.join("merged"));
    assert_eq!(code, 0, "{err}");
    let shard = snapshot(&shards[1]);
    assert!(shard.contains_key("scan.json") && !shard.contains_key(JOURNAL));
    assert!(!shard.contains_key(&staged) && !shard.contains_key(LOCK));
    for f in ["scan.csv", "samples.csv"] {
        assert_eq!(
            std::fs::read(root.join("merged").join(f)).ok(),
            std::fs::read(root.join("reference").join(f)).ok(),
            "{f}"
        );
    }
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn a_new_optimisation_leaves_the_earlier_set_whole_until_its_own_is_complete() {
    let dir = tmp("optimize");
    let o = dir.to_str().unwrap();
    let (code, _, err) = zdt1(&dir, "8", "3", &[]);
    assert_eq!(code, 0, "{err}");
    let before = snapshot(&dir);
    assert!(before.contains_key("checkpoint.json") && before.contains_key("pareto.csv"));
    // A new run, killed after a few generations.
    let long = [
        "--problem",
        "zdt1",
        "--pop",
        "100",
        "--gens",
        "60",
        "--seed",
        "3",
    ];
    let mut child = Command::new(env!("CARGO_BIN_EXE_isdlab"))
        .arg("optimize")
        .args(long)
        .args(["--out", o])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn");
    let partial = dir.join("checkpoint.partial.json");
    let started = Instant::now();
    let generation = || {
        std::fs::read_to_string(&partial)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["generation"].as_u64())
            .unwrap_or(0)
    };
    while generation() < 3
        && child.try_wait().ok().flatten().is_none()
        && started.elapsed() < Duration::from_secs(60)
    {
        std::thread::sleep(Duration::from_millis(1));
    }
    let _ = child.kill();
    let _ = child.wait();
    let g = generation();
    assert!((3..60).contains(&g), "killed at generation {g}");
    let mut after = snapshot(&dir);
    assert!(after.remove("checkpoint.partial.json").is_some());
    after.remove(LOCK); // the killed run's, taken by the next
                        // A kill during a checkpoint's write leaves its temporary, which the
                        // next run removes.
    after.retain(|n, _| !n.starts_with(".checkpoint.partial.json."));
    same_files(
        &after,
        &before,
        "the earlier set whole beside the new run's checkpoint",
    );
    // The new run resumes from its own checkpoint, and its set replaces
    // the earlier one whole.
    let (code, _, err) = zdt1(&dir, "100", "60", &["--seed", "3", "--resume"]);
    assert_eq!(code, 0, "{err}");
    let now = snapshot(&dir);
    assert!(!now.contains_key("checkpoint.partial.json"));
    let state: serde_json::Value =
        serde_json::from_slice(&now["checkpoint.json"]).expect("checkpoint.json");
    assert_eq!(state["generation"], 60);
    let run: serde_json::Value = serde_json::from_slice(&now["run.json"]).unwrap();
    assert_eq!(run["settings"]["pop_size"], 100, "{run}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_refused_resume_creates_no_output_directory() {
    for problem in [&["--problem", "zdt1"][..], &["--topology", "L4"][..]] {
        let dir = tmp("no-such-run");
        let mut a = vec!["optimize"];
        a.extend_from_slice(problem);
        a.extend([
            "--pop",
            "8",
            "--gens",
            "2",
            "--out",
            dir.to_str().unwrap(),
            "--resume",
            "--quiet",
        ]);
        let (code, _, err) = isdlab(&a);
        assert_eq!(code, 2, "{a:?}: {err}");
        assert!(err.contains("checkpoint.json"), "{err}");
        assert!(!dir.exists(), "{a:?} created {}", dir.display());
    }
}
