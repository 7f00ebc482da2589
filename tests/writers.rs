//! One writer per output directory: a command refuses a directory that
//! another isdlab process is writing (exit status 2, the directory and the
//! holder's pid named), takes one whose holder is gone and leaves no lock
//! file behind; a merge never writes into one of its inputs.

mod common;

use std::path::{Path, PathBuf};

use common::{isdlab, merge, two_scan_shards};
use isdlab::files::{DirLock, LOCK};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isdlab-writers-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn files_of(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|r| {
            r.flatten()
                .map(|e| e.file_name().to_string_lossy().to_string())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

#[test]
fn a_second_writer_is_refused_with_the_holders_pid_and_writes_nothing() {
    let dir = tmp("held");
    // This test process holds the directory, as a running scan would.
    let lock = DirLock::acquire(&dir).expect("lock");
    let d = dir.to_str().unwrap();
    let pid = format!("(pid {})", std::process::id());
    let cases: [&[&str]; 5] = [
        &[
            "scan",
            "--inertance",
            "0:100:2",
            "--topology",
            "L4",
            "--duration",
            "0.5",
            "--out",
            d,
            "--quiet",
        ],
        &["simulate", "--duration", "0.5", "--out", d],
        &[
            "optimize",
            "--problem",
            "zdt1",
            "--pop",
            "8",
            "--gens",
            "2",
            "--out",
            d,
            "--quiet",
        ],
        &[
            "optimize",
            "--topology",
            "L4",
            "--pop",
            "8",
            "--gens",
            "2",
            "--duration",
            "0.5",
            "--out",
            d,
            "--quiet",
        ],
        &[
            "reproduce",
            "liu2023",
            "--seeds",
            "2",
            "--out",
            d,
            "--quiet",
        ],
    ];
    for args in cases {
        let (code, _, stderr) = isdlab(args);
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert!(
            stderr.contains(d)
                && stderr.contains(&pid)
                && stderr.contains("another isdlab process"),
            "{args:?}: {stderr}"
        );
        assert_eq!(
            files_of(&dir),
            [LOCK],
            "{args:?} wrote into a held directory"
        );
    }
    // Released (the holder ended): the same scan runs.
    drop(lock);
    let (code, _, stderr) = isdlab(cases[0]);
    assert_eq!(code, 0, "{stderr}");
    assert!(dir.join("scan.csv").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_lock_of_a_process_that_is_gone_is_taken() {
    let dir = tmp("stale");
    std::fs::create_dir_all(&dir).unwrap();
    // What a killed run leaves: the lock file with its pid, unlocked.
    std::fs::write(dir.join(LOCK), "4194303").unwrap();
    let (code, _, stderr) = isdlab(&[
        "simulate",
        "--duration",
        "0.5",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(dir.join("metrics.json").is_file());
    // Taken, and let go when the run ended: no lock file is left.
    assert!(!dir.join(LOCK).exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_merge_into_one_of_its_shards_is_refused() {
    let root = tmp("merge");
    let shards = two_scan_shards(&root, "0:100:2");
    let shard = |i: usize| shards[i - 1].clone();
    let before = std::fs::read(shard(1).join("scan.csv")).unwrap();
    // The same directory under another name too.
    let aliased = root.join("s2").join("..").join("s1");
    for out in [shard(1), aliased] {
        let (code, _, stderr) = merge(&shards, &out);
        assert_eq!(code, 2, "{stderr}");
        assert!(stderr.contains("is one of the shards to merge"), "{stderr}");
        assert_eq!(std::fs::read(shard(1).join("scan.csv")).unwrap(), before);
    }
    let merged = root.join("merged");
    let (code, _, stderr) = merge(&shards, &merged);
    assert_eq!(code, 0, "{stderr}");
    let rows = std::fs::read_to_string(merged.join("scan.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(rows, 1 + 4, "a header and 2 topologies × 2 points");
    let _ = std::fs::remove_dir_all(&root);
}
