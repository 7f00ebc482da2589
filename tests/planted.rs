//! A hostile neighbour on a shared file system, and a file system that
//! fails: something planted where isdlab writes (a symbolic link, dangling
//! or not, a directory, a FIFO; an immutable file) is refused naming it or
//! leaves the earlier set whole, nothing is ever written outside the
//! output directory, and the next run into it succeeds; a crash part-way
//! through a commit is finished, and `isdlab check` says whether a set is
//! whole; a full disk and a read-only one are named.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::{isdlab, small_scan, SmallDisk};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isdlab-planted-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The regular files of `dir` (a link is not followed) and their bytes.
fn regular_files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_type().unwrap().is_file())
        .map(|e| {
            let name = e.file_name().to_string_lossy().to_string();
            (name, std::fs::read(e.path()).unwrap())
        })
        .collect()
}

/// Removes what was planted at `p`.
fn unplant(p: &Path) {
    if std::fs::symlink_metadata(p).unwrap().is_dir() {
        std::fs::remove_dir(p).unwrap();
    } else {
        std::fs::remove_file(p).unwrap();
    }
}

type Plant<'a> = Box<dyn Fn(&Path) + 'a>;

/// The plants: (what the message calls it, how to plant it at a path).
fn plants(victim: &Path) -> Vec<(&'static str, Plant<'_>)> {
    vec![
        (
            "a symbolic link",
            Box::new(move |p: &Path| std::os::unix::fs::symlink(victim, p).unwrap()),
        ),
        (
            "a symbolic link",
            Box::new(|p: &Path| {
                std::os::unix::fs::symlink(p.with_file_name("../nowhere"), p).unwrap()
            }),
        ),
        (
            "a directory",
            Box::new(|p: &Path| std::fs::create_dir(p).unwrap()),
        ),
        ("a FIFO", Box::new(|p: &Path| mkfifo(p))),
    ]
}

fn mkfifo(p: &Path) {
    let c = std::ffi::CString::new(p.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(
        unsafe { libc::mkfifo(c.as_ptr(), 0o600) },
        0,
        "mkfifo {}",
        p.display()
    );
}

/// Something other than a regular file planted where the lock file goes
/// (a symbolic link, dangling or not, a directory, a FIFO) is refused with
/// exit status 2 naming it, before anything is computed; nothing is
/// written through it or beside it; once it is removed the next run into
/// the directory succeeds.
#[test]
fn a_planted_lock_is_refused_naming_it_and_nothing_is_written_outside() {
    let root = tmp("planted-lock");
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let victim = root.join("victim");
    std::fs::write(&victim, "precious").unwrap();
    for (i, (kind, plant)) in plants(&victim).iter().enumerate() {
        let dir = root.join(format!("out{i}"));
        std::fs::create_dir_all(&dir).unwrap();
        let lock = dir.join(".isdlab-lock");
        plant(&lock);
        let d = dir.to_string_lossy().to_string();
        let (code, _, err) = isdlab(&["simulate", "--duration", "0.1", "--out", &d]);
        assert_eq!(code, 2, "{kind}: {err}");
        assert!(
            err.contains(&format!("{} is {kind}", lock.display())),
            "{kind}: {err}"
        );
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
        assert!(!root.join("nowhere").exists(), "{kind}: written through");
        let listed: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert_eq!(listed.len(), 1, "{kind}: only the plant in {d}");
        // Removed, the directory is usable.
        unplant(&lock);
        let (code, _, err) = isdlab(&["simulate", "--duration", "0.1", "--out", &d]);
        assert_eq!(code, 0, "{kind}, removed: {err}");
        assert!(dir.join("metrics.json").exists());
    }
    let _ = std::fs::remove_dir_all(&root);
}

/// A symbolic link or FIFO planted at a scan's partial files
/// (`scan.csv.partial`, `samples.csv.partial`) is refused with exit status
/// 2 naming it: nothing is written through the link, the FIFO does not
/// block the scan, no debris is left, and the next scan succeeds.
#[test]
fn a_planted_partial_file_is_refused_naming_it() {
    let root = tmp("planted-partial");
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let victim = root.join("victim");
    std::fs::write(&victim, "precious").unwrap();
    let cases: [(&str, bool, &str); 4] = [
        ("scan.csv.partial", false, "a symbolic link"),
        ("scan.csv.partial", true, "a FIFO"),
        ("samples.csv.partial", false, "a symbolic link"),
        ("samples.csv.partial", true, "a FIFO"),
    ];
    for (i, (name, is_fifo, kind)) in cases.iter().enumerate() {
        let dir = root.join(format!("scan{i}"));
        std::fs::create_dir_all(&dir).unwrap();
        let plant = dir.join(name);
        if *is_fifo {
            mkfifo(&plant);
        } else {
            std::os::unix::fs::symlink(&victim, &plant).unwrap();
        }
        let d = dir.to_string_lossy().to_string();
        let args = small_scan(&d, &["--roads", "2"]);
        let (code, _, err) = isdlab(&args);
        assert_eq!(code, 2, "{name} {kind}: {err}");
        assert!(
            err.contains(&format!("{} is {kind}", plant.display())),
            "{name} {kind}: {err}"
        );
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
        let left: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .collect();
        assert_eq!(left, vec![name.to_string()], "{name} {kind}: debris");
        std::fs::remove_file(&plant).unwrap();
        let (code, _, err) = isdlab(&args);
        assert_eq!(code, 0, "{name} {kind}, removed: {err}");
        assert!(dir.join("scan.csv").is_file() && dir.join("samples.csv").is_file());
    }
    let _ = std::fs::remove_dir_all(&root);
}

/// Each result file of an earlier set, and the set's manifest, replaced by
/// each plant: the next run is refused with exit status 2 naming it before
/// anything is computed, nothing is written through it or beside it, the
/// rest of the earlier set is as it was, and once the plant is removed the
/// next run succeeds and `isdlab check` finds its set whole. A plant at a
/// result name in a directory that has no set yet is refused alike, and so
/// is one in a scan's and an optimisation's directory.
#[test]
fn a_planted_result_file_is_refused_naming_it_and_the_earlier_set_stays() {
    let root = tmp("result-files");
    std::fs::create_dir_all(&root).unwrap();
    let victim = root.join("victim");
    std::fs::write(&victim, "precious").unwrap();
    let names = [
        "metrics.json",
        "timeseries.csv",
        "psd.csv",
        "timeseries.png",
        "psd.png",
        ".isdlab-files",
    ];
    let simulate = |d: &str, duration: &str| {
        isdlab(&[
            "simulate",
            "--duration",
            duration,
            "--every",
            "20",
            "--out",
            d,
        ])
    };
    let mut cases = 0;
    for name in names {
        for (k, (kind, plant)) in plants(&victim).iter().enumerate() {
            let dir = root.join(format!("{}-{k}", name.trim_start_matches('.')));
            let d = dir.to_string_lossy().to_string();
            let (code, _, err) = simulate(&d, "0.1");
            assert_eq!(code, 0, "{err}");
            let path = dir.join(name);
            std::fs::remove_file(&path).unwrap();
            let mut before = regular_files(&dir);
            plant(&path);
            let (code, _, err) = simulate(&d, "0.2");
            assert_eq!(code, 2, "{name} as {kind}: {err}");
            assert!(
                err.contains(&format!("{} is {kind}", path.display())),
                "{name} as {kind}: {err}"
            );
            assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
            assert!(!root.join("nowhere").exists(), "{name}: written through");
            assert_eq!(regular_files(&dir), before, "{name} as {kind}");
            unplant(&path);
            let (code, _, err) = simulate(&d, "0.2");
            assert_eq!(code, 0, "{name} as {kind}, removed: {err}");
            before.remove("metrics.json");
            assert_ne!(
                regular_files(&dir).remove("psd.csv"),
                before.remove("psd.csv")
            );
            let (code, out, err) = isdlab(&["check", &d]);
            assert_eq!(code, 0, "{name} as {kind}, check: {out}{err}");
            cases += 1;
        }
    }
    // No earlier set: a result name is known before anything is computed.
    let fresh = root.join("fresh");
    std::fs::create_dir_all(&fresh).unwrap();
    std::os::unix::fs::symlink(&victim, fresh.join("timeseries.png")).unwrap();
    let (code, _, err) = simulate(fresh.to_str().unwrap(), "0.1");
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("timeseries.png is a symbolic link"), "{err}");
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
    // A scan's rows and an optimisation's front.
    let scan = root.join("scan");
    let s = scan.to_string_lossy().to_string();
    let scan_args = small_scan(&s, &[]);
    assert_eq!(isdlab(&scan_args).0, 0);
    std::fs::remove_file(scan.join("scan.csv")).unwrap();
    std::os::unix::fs::symlink(&victim, scan.join("scan.csv")).unwrap();
    let (code, _, err) = isdlab(&scan_args);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("scan.csv is a symbolic link"), "{err}");
    let opt = root.join("opt");
    assert_eq!(common::zdt1(&opt, "8", "2", &[]).0, 0);
    std::fs::remove_file(opt.join("pareto.csv")).unwrap();
    std::fs::create_dir(opt.join("pareto.csv")).unwrap();
    let (code, _, err) = common::zdt1(&opt, "8", "2", &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("pareto.csv is a directory"), "{err}");
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
    println!("{} plants refused, each directory usable after", cases + 3);
    let _ = std::fs::remove_dir_all(&root);
}

/// An immutable file of the earlier set (`chattr +i`, as root where the
/// file system has it) makes the commit fail part-way: it is rolled back,
/// the earlier set is whole (`isdlab check` passes), no journal or
/// temporary is left, and the next run succeeds once the flag is cleared.
#[test]
fn an_immutable_result_file_rolls_the_commit_back_to_the_earlier_set() {
    let dir = tmp("immutable");
    let d = dir.to_string_lossy().to_string();
    let simulate = |duration: &str| isdlab(&["simulate", "--duration", duration, "--out", &d]);
    assert_eq!(simulate("0.1").0, 0);
    let chattr = |flag: &str, name: &str| {
        std::process::Command::new("chattr")
            .args([flag, dir.join(name).to_str().unwrap()])
            .output()
            .is_ok_and(|o| o.status.success())
    };
    // The first file a commit renames, the last, and one between.
    for name in ["metrics.json", "psd.csv", "timeseries.png"] {
        let before = regular_files(&dir);
        if !chattr("+i", name) {
            eprintln!("SKIPPED (chattr +i is not available here): the immutable-file case");
            return;
        }
        let (code, _, err) = simulate("0.2");
        assert!(chattr("-i", name));
        assert_eq!(code, 1, "{name}: {err}");
        assert!(
            err.contains(name) && err.contains("rolled back") && err.contains("whole"),
            "{name}: {err}"
        );
        assert_eq!(regular_files(&dir), before, "{name}: the earlier set");
        let (code, out, err) = isdlab(&["check", &d]);
        assert_eq!(code, 0, "{name}: {out}{err}");
    }
    let (code, _, err) = simulate("0.2");
    assert_eq!(code, 0, "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `isdlab check DIR` finishes a commit a crash cut short (the new set
/// then verifies), names a file changed or missing (exit status 1) and
/// refuses a directory isdlab did not write (exit status 2).
#[test]
fn check_finishes_an_interrupted_commit_and_names_what_does_not_verify() {
    let root = tmp("check");
    let (a, b) = (root.join("a"), root.join("b"));
    for (dir, duration) in [(&a, "0.1"), (&b, "0.2")] {
        let (code, _, err) = isdlab(&[
            "simulate",
            "--duration",
            duration,
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
    }
    let new = regular_files(&b);
    // B's set staged in A as temporaries of a process that died after
    // writing the journal and renaming two of them.
    let mut renames = Vec::new();
    for (name, bytes) in &new {
        let staged = format!(".{name}.4000000.tmp");
        std::fs::write(a.join(&staged), bytes).unwrap();
        renames.push(format!(r#"["{staged}","{name}"]"#));
    }
    std::fs::write(
        a.join(isdlab::files::JOURNAL),
        format!(
            r#"{{"renames":[{}],"removals":[],"backups":[]}}"#,
            renames.join(",")
        ),
    )
    .unwrap();
    for name in new.keys().take(2) {
        std::fs::rename(a.join(format!(".{name}.4000000.tmp")), a.join(name)).unwrap();
    }
    let d = a.to_string_lossy().to_string();
    let (code, out, err) = isdlab(&["check", &d]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains("finished the write a crash had interrupted"),
        "{out}"
    );
    assert!(
        out.contains(&format!("{d}: 5 of 5 files verified: the set is whole")),
        "{out}"
    );
    assert_eq!(regular_files(&a), new, "the new set, whole, nothing else");
    // A changed byte and a missing file.
    let mut psd = std::fs::read(a.join("psd.csv")).unwrap();
    *psd.last_mut().unwrap() ^= 1;
    std::fs::write(a.join("psd.csv"), psd).unwrap();
    std::fs::remove_file(a.join("timeseries.png")).unwrap();
    let (code, out, err) = isdlab(&["check", &d]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(out.contains("changed    psd.csv"), "{out}");
    assert!(out.contains("missing    timeseries.png"), "{out}");
    assert!(err.contains("2 of 5 files do not verify"), "{err}");
    let (code, out, _) = isdlab(&["check", &d, "--json"]);
    assert_eq!(code, 1);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["whole"], false);
    let status: BTreeMap<String, String> = v["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            (
                f["name"].as_str().unwrap().into(),
                f["status"].as_str().unwrap().into(),
            )
        })
        .collect();
    assert_eq!(status["psd.csv"], "changed");
    assert_eq!(status["timeseries.png"], "missing");
    assert_eq!(status["metrics.json"], "ok");
    // Not a result directory.
    let (code, _, err) = isdlab(&["check", root.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("not an isdlab result directory"), "{err}");
    let _ = std::fs::remove_dir_all(&root);
}

/// A full disk that takes a run's CSVs but not its plot names the plot and
/// "No space left on device"; a resume in a directory that has become
/// read-only names the checkpoint it cannot continue from.
#[test]
fn a_full_disk_names_the_plot_and_a_read_only_resume_names_the_checkpoint() {
    let mnt = tmp("disk");
    let Some(disk) = SmallDisk::mount(&mnt, "2m") else {
        eprintln!(
            "SKIPPED (cannot mount a small tmpfs here): the full-disk plot and read-only resume"
        );
        return;
    };
    let out = mnt.join("sim");
    let o = out.to_string_lossy().to_string();
    std::fs::create_dir_all(&out).unwrap();
    disk.fill_leaving(48 << 10);
    let (code, _, err) = isdlab(&[
        "simulate",
        "--duration",
        "0.1",
        "--every",
        "20",
        "--out",
        &o,
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains(".png")
            && err.contains("No space left on device")
            && !err.contains("ImageError"),
        "{err}"
    );
    assert!(regular_files(&out).is_empty(), "no debris");
    std::fs::remove_file(mnt.join("filler")).unwrap();
    let opt = mnt.join("opt");
    assert_eq!(common::zdt1(&opt, "8", "2", &[]).0, 0);
    let remounted = std::process::Command::new("mount")
        .args(["-o", "remount,ro", mnt.to_str().unwrap()])
        .status()
        .is_ok_and(|s| s.success());
    assert!(remounted, "remount read-only");
    let (code, _, err) = common::zdt1(&opt, "8", "4", &["--resume"]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("Read-only file system")
            && err.contains(&format!("{}", opt.join("checkpoint.json").display())),
        "{err}"
    );
}

/// The result names checked before anything is computed hold a scan's
/// plot of every metric.
#[test]
fn the_result_names_hold_every_metrics_plot() {
    for (m, _) in isdlab::engine::metrics::METRIC_NAMES {
        let plot = format!("{m}.png");
        assert!(
            isdlab::files::RESULT_NAMES.contains(&plot.as_str()),
            "{plot}"
        );
    }
}
