//! Resumes and merges verify what they trust: a scan's checkpoint carries
//! a checksum of itself and the hash of the rows it keeps, and a finished
//! scan records its row count and hash, which merge checks. Anything else
//! is refused with exit status 2 and nothing changed. Inputs that are not
//! regular files are refused at once, never read.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{isdlab, merge, two_scan_shards};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isdlab-verified-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Every file of a directory and its bytes (but the lock file, which the
/// killed run left and a refused resume takes and lets go of).
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        if e.file_name() == isdlab::files::LOCK {
            continue;
        }
        let p = e.path();
        let bytes = if p.is_file() {
            std::fs::read(&p).unwrap()
        } else {
            b"<dir>".to_vec()
        };
        out.insert(e.file_name().to_string_lossy().to_string(), bytes);
    }
    out
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

const SCAN: [&str; 10] = [
    "--grid",
    "cf=500:4000:2000",
    "--topology",
    "L4",
    "--duration",
    "0.5",
    "--batch",
    "8",
    "--threads",
    "1",
];

/// A scan killed after at least 16 of its 2000 points: its partial files
/// and checkpoint.
fn interrupted() -> PathBuf {
    let out = tmp("interrupted");
    let mut child = Command::new(env!("CARGO_BIN_EXE_isdlab"))
        .args(["scan", "--quiet"])
        .args(SCAN)
        .args(["--out", out.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    let progress = out.join("scan.progress.json");
    let started = Instant::now();
    loop {
        let next = std::fs::read_to_string(&progress)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["next_point"].as_u64())
            .unwrap_or(0);
        if next >= 16 {
            break;
        }
        assert!(started.elapsed() < Duration::from_secs(120), "no progress");
        assert!(child.try_wait().unwrap().is_none(), "the scan ended early");
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(progress.is_file() && !out.join("scan.json").exists());
    out
}

fn resume(dir: &Path) -> (i32, String, String) {
    let mut a: Vec<&str> = vec!["scan", "--quiet"];
    a.extend(SCAN);
    a.extend(["--out", dir.to_str().unwrap(), "--resume"]);
    isdlab(&a)
}

fn edit_progress(dir: &Path, edit: impl Fn(&mut serde_json::Value)) {
    let p = dir.join("scan.progress.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    edit(&mut v);
    std::fs::write(&p, v.to_string()).unwrap();
}

/// The bytes of scan.csv.partial the checkpoint keeps.
fn kept(dir: &Path) -> usize {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("scan.progress.json")).unwrap())
            .unwrap();
    v["scan_bytes"].as_u64().unwrap() as usize
}

fn edit_partial(dir: &Path, edit: impl Fn(&mut Vec<u8>, usize)) {
    let p = dir.join("scan.csv.partial");
    let mut bytes = std::fs::read(&p).unwrap();
    edit(&mut bytes, kept(dir));
    std::fs::write(&p, bytes).unwrap();
}

type Damage = (&'static str, Box<dyn Fn(&Path)>, &'static str);

fn damages() -> Vec<Damage> {
    let not_recorded = "are not those the checkpoint recorded";
    vec![
        (
            "a flipped digit",
            Box::new(|d: &Path| {
                edit_partial(d, |b, n| {
                    let header = b.iter().position(|&c| c == b'\n').unwrap();
                    let i = (header..n).rev().find(|&i| b[i].is_ascii_digit()).unwrap();
                    b[i] = if b[i] == b'9' { b'8' } else { b[i] + 1 };
                })
            }),
            not_recorded,
        ),
        (
            "two swapped rows",
            Box::new(|d: &Path| {
                edit_partial(d, |b, n| {
                    let text = String::from_utf8(b[..n].to_vec()).unwrap();
                    let mut lines: Vec<&str> = text.lines().collect();
                    lines.swap(1, 2);
                    let swapped = lines.join("\n") + "\n";
                    b.splice(..n, swapped.into_bytes());
                })
            }),
            not_recorded,
        ),
        (
            "a zero-filled tail",
            Box::new(|d: &Path| edit_partial(d, |b, n| b[n - 64..n].fill(0))),
            not_recorded,
        ),
        (
            "next_point + 8",
            Box::new(|d: &Path| {
                edit_progress(d, |v| {
                    v["next_point"] = (v["next_point"].as_u64().unwrap() + 8).into()
                })
            }),
            "checksum",
        ),
        (
            "scan_bytes − 300",
            Box::new(|d: &Path| {
                edit_progress(d, |v| {
                    v["scan_bytes"] = (v["scan_bytes"].as_u64().unwrap() - 300).into()
                })
            }),
            "checksum",
        ),
        (
            "a checkpoint without checksums (the earlier format)",
            Box::new(|d: &Path| {
                edit_progress(d, |v| {
                    let o = v.as_object_mut().unwrap();
                    for k in ["scan_fnv", "samples_fnv", "checksum"] {
                        o.remove(k);
                    }
                })
            }),
            "unreadable checkpoint",
        ),
        (
            "the partial file removed",
            Box::new(|d: &Path| std::fs::remove_file(d.join("scan.csv.partial")).unwrap()),
            "start afresh",
        ),
        (
            "the partial file a directory",
            Box::new(|d: &Path| {
                std::fs::remove_file(d.join("scan.csv.partial")).unwrap();
                std::fs::create_dir(d.join("scan.csv.partial")).unwrap();
            }),
            "is a directory",
        ),
        (
            "the checkpoint a directory",
            Box::new(|d: &Path| {
                std::fs::remove_file(d.join("scan.progress.json")).unwrap();
                std::fs::create_dir(d.join("scan.progress.json")).unwrap();
            }),
            "is a directory",
        ),
    ]
}

#[test]
fn a_damaged_scan_checkpoint_is_refused_and_nothing_changes() {
    let base = interrupted();
    for (name, damage, needle) in damages() {
        let dir = tmp(&format!("damaged-{}", name.len()));
        copy_dir(&base, &dir);
        damage(&dir);
        let before = snapshot(&dir);
        let (code, _, err) = resume(&dir);
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.contains(needle), "{name}: {err}");
        assert_eq!(snapshot(&dir), before, "{name}: the directory changed");
        let _ = std::fs::remove_dir_all(&dir);
    }
    // Undamaged, it resumes to every row of the grid.
    let (code, _, err) = resume(&base);
    assert_eq!(code, 0, "{err}");
    let rows = std::fs::read_to_string(base.join("scan.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(rows, 1 + 2000);
    let record: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(base.join("scan.json")).unwrap()).unwrap();
    assert_eq!(record["rows"], 2000);
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn merge_verifies_each_shards_rows_and_hash() {
    let root = tmp("merge");
    let shards = two_scan_shards(&root, "0:100:3");
    let out = root.join("merged");
    let merge_all = || merge(&shards, &out);
    let csv = shards[0].join("scan.csv");
    let whole = std::fs::read_to_string(&csv).unwrap();
    // A shard that lost its last row, and one that holds the other's rows.
    let short: String = whole
        .lines()
        .take(whole.lines().count() - 1)
        .map(|l| format!("{l}\n"))
        .collect();
    let other = std::fs::read_to_string(shards[1].join("scan.csv")).unwrap();
    for (name, text) in [("a lost row", short), ("the other shard's rows", other)] {
        std::fs::write(&csv, &text).unwrap();
        let (code, _, err) = merge_all();
        assert_eq!(code, 2, "{name}: {err}");
        assert!(
            err.contains(csv.to_str().unwrap()) && err.contains("was changed or is incomplete"),
            "{name}: {err}"
        );
        assert!(
            !out.exists(),
            "{name}: a failed merge wrote {}",
            out.display()
        );
    }
    std::fs::write(&csv, &whole).unwrap();
    let (code, _, err) = merge_all();
    assert_eq!(code, 0, "{err}");
    let merged: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("scan.json")).unwrap()).unwrap();
    assert_eq!(merged["rows"], 6, "2 topologies × 3 points");
    let _ = std::fs::remove_dir_all(&root);
}

/// Runs isdlab and fails the test if it does not end within 30 s (a read
/// that blocks).
fn ends(args: &[&str]) -> (i32, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_isdlab"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let started = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
            return (status.code().unwrap_or(-1), err);
        }
        if started.elapsed() > Duration::from_secs(30) {
            let _ = child.kill();
            panic!("{args:?} did not end within 30 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn special_files_are_refused_at_once() {
    let dir = tmp("special");
    std::fs::create_dir_all(&dir).unwrap();
    let fifo = dir.join("fifo");
    let made = Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success());
    let png = dir.join("plot.png");
    std::fs::write(
        &png,
        [
            0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a, 0xff, 0xfe, 0x00,
        ],
    )
    .unwrap();
    let f = fifo.to_str().unwrap();
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    let mut cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["scan", "--points", "/dev/zero", "--out", o],
            "not a regular file",
        ),
        (
            vec!["scan", "--points", dir.to_str().unwrap(), "--out", o],
            "is a directory",
        ),
        (
            vec!["scan", "--points", png.to_str().unwrap(), "--out", o],
            "--points",
        ),
        (
            vec!["simulate", "--config", "/dev/zero"],
            "not a regular file",
        ),
    ];
    if made {
        cases.push((vec!["simulate", "--config", f], "not a regular file"));
        cases.push((
            vec!["scan", "--points", f, "--out", o],
            "not a regular file",
        ));
    }
    for (args, needle) in &cases {
        let (code, err) = ends(args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    assert!(!out.exists(), "a refused input wrote {}", out.display());
    let _ = std::fs::remove_dir_all(&dir);
}
