//! Shared helpers of the integration tests.
#![allow(dead_code)]
pub mod slurm;

use std::process::Command;

/// Runs the `isdlab` binary: (exit status, stdout, stderr).
pub fn isdlab(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_isdlab"))
        .args(args)
        .output()
        .expect("run isdlab");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

/// The command exits 2 with a message that names `needle`.
pub fn assert_bad_input(args: &[&str], needle: &str) {
    let (code, _, stderr) = isdlab(args);
    assert_eq!(code, 2, "{args:?}: {stderr}");
    assert!(
        stderr.contains(needle),
        "{args:?}: message '{stderr}' should name '{needle}'"
    );
}

/// True under CI (CI set, and not "false" or "0"): a GPU test that finds
/// no adapter must fail there, not skip.
pub fn under_ci() -> bool {
    std::env::var("CI")
        .map(|v| !v.is_empty() && v != "false" && v != "0")
        .unwrap_or(false)
}

/// Runs a GPU command: its stdout, or None (skipped, said on stderr) when
/// there is no adapter outside CI; under CI a missing adapter fails.
pub fn gpu_run(args: &[&str]) -> Option<String> {
    let (code, stdout, stderr) = isdlab(args);
    if code != 0 && stderr.contains("no GPU adapter") {
        assert!(!under_ci(), "CI: no GPU adapter: {stderr}");
        eprintln!("SKIPPED (no GPU adapter): {stderr}");
        return None;
    }
    assert_eq!(code, 0, "isdlab {args:?}: {stderr}");
    Some(stdout)
}

/// Runs an inertance sweep of L4 and L5 (`inertance` as START:END:COUNT,
/// 0.5 s) in two shards into `root/s1` and `root/s2`; returns the two
/// directories.
pub fn two_scan_shards(root: &std::path::Path, inertance: &str) -> [std::path::PathBuf; 2] {
    let dirs = [root.join("s1"), root.join("s2")];
    for (i, dir) in dirs.iter().enumerate() {
        let shard = format!("{}/2", i + 1);
        let (code, _, stderr) = isdlab(&[
            "scan",
            "--inertance",
            inertance,
            "--topology",
            "L4,L5",
            "--duration",
            "0.5",
            "--shard",
            &shard,
            "--out",
            dir.to_str().unwrap(),
            "--quiet",
        ]);
        assert_eq!(code, 0, "shard {shard}: {stderr}");
    }
    dirs
}

/// `isdlab merge` of `shards` into `out`.
pub fn merge(shards: &[std::path::PathBuf], out: &std::path::Path) -> (i32, String, String) {
    let mut args = vec!["merge".to_string()];
    args.extend(shards.iter().map(|d| d.display().to_string()));
    args.extend(["--out".to_string(), out.display().to_string()]);
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    isdlab(&a)
}

/// The regular files of `dir` and their bytes, by name.
pub fn snapshot(dir: &std::path::Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    let mut out = std::collections::BTreeMap::new();
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let p = e.path();
            if p.is_file() {
                out.insert(
                    e.file_name().to_string_lossy().to_string(),
                    std::fs::read(&p).unwrap_or_default(),
                );
            }
        }
    }
    out
}

/// A small tmpfs mounted at a directory (a disk that fills up), unmounted
/// and removed when dropped.
pub struct SmallDisk(pub std::path::PathBuf);

impl SmallDisk {
    /// Mounts a tmpfs of `size` (as mount's `size=`, e.g. `1m`) at `dir`;
    /// None where this machine does not let the tests mount one.
    pub fn mount(dir: &std::path::Path, size: &str) -> Option<SmallDisk> {
        std::fs::create_dir_all(dir).ok()?;
        let mounted = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(dir)
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false);
        if !mounted {
            let _ = std::fs::remove_dir_all(dir);
            return None;
        }
        Some(SmallDisk(dir.to_path_buf()))
    }

    /// Fills the disk to its last byte with `DIR/filler`, then frees
    /// `keep` bytes of it.
    pub fn fill_leaving(&self, keep: u64) {
        use std::io::Write;
        let path = self.0.join("filler");
        let mut filler = std::fs::File::create(&path).unwrap();
        let chunk = vec![0u8; 4096];
        while filler
            .write_all(&chunk)
            .and_then(|()| filler.flush())
            .is_ok()
        {}
        while filler.write_all(&chunk[..1]).is_ok() {}
        drop(filler);
        let len = std::fs::metadata(&path).unwrap().len();
        let f = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
        f.set_len(len.saturating_sub(keep)).unwrap();
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount").arg(&self.0).status();
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// `isdlab optimize --problem zdt1 --pop POP --gens GENS --out OUT --quiet`
/// and `extra`.
pub fn zdt1(out: &std::path::Path, pop: &str, gens: &str, extra: &[&str]) -> (i32, String, String) {
    let o = out.to_str().expect("a UTF-8 path");
    let mut a = vec![
        "optimize",
        "--problem",
        "zdt1",
        "--pop",
        pop,
        "--gens",
        gens,
        "--out",
        o,
        "--quiet",
    ];
    a.extend_from_slice(extra);
    isdlab(&a)
}

/// Leaves `dir` as a crash after all but the last rename of a commit
/// leaves it: `name` back at its temporary and the journal naming the
/// rename still to do. Returns the temporary's name.
pub fn cut_commit_short(dir: &std::path::Path, name: &str) -> String {
    let staged = format!(".{name}.4000000.tmp");
    std::fs::rename(dir.join(name), dir.join(&staged)).unwrap();
    std::fs::write(
        dir.join(isdlab::files::JOURNAL),
        format!(r#"{{"renames":[["{staged}","{name}"]],"removals":[]}}"#),
    )
    .unwrap();
    staged
}

/// A two-point scan of L4 into `out`, with `extra` flags.
pub fn small_scan<'a>(out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec![
        "scan",
        "--grid",
        "kf=6000:9000:2",
        "--duration",
        "0.2",
        "--topology",
        "L4",
        "--out",
        out,
        "--quiet",
    ];
    args.extend_from_slice(extra);
    args
}
