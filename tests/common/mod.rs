//! Shared helpers of the integration tests.
#![allow(dead_code)]
pub mod slurm;

use std::process::Command;
use std::sync::Arc;

use isdlab::config::Config;
use isdlab::engine::cpu::{make_road, simulate_lane, RunOptions};
use isdlab::engine::dynamics::ModelContext;
use isdlab::engine::timeseries::TimeSeries;
use isdlab::engine::{Lane, LaneResult};
use isdlab::model::maneuver::ManeuverKind;
use isdlab::model::network::{resolve, Topology};
use isdlab::model::road::RoadProfile;

pub fn topology(name: &str) -> Arc<Topology> {
    Arc::new(resolve(name).expect("preset"))
}

/// A config on a flat road with the given manoeuvre.
pub fn flat(kind: ManeuverKind) -> Config {
    let mut cfg = Config::default();
    cfg.road.class = None;
    cfg.maneuver.kind = kind;
    cfg
}

/// Runs one lane and records every step.
pub fn run(cfg: &Config, topo: &str) -> (LaneResult, TimeSeries) {
    let ctx = ModelContext::new(cfg);
    let road = make_road(cfg, &ctx, cfg.road.seed).expect("road");
    run_on(cfg, topo, &road)
}

pub fn run_on(cfg: &Config, topo: &str, road: &RoadProfile) -> (LaneResult, TimeSeries) {
    cfg.validate().expect("valid config");
    let ctx = ModelContext::new(cfg);
    let lane = Lane {
        topology: topology(topo),
        params: cfg.suspension,
        road_seed: cfg.road.seed,
    };
    let (r, ts) = simulate_lane(
        cfg,
        &ctx,
        &lane,
        road,
        RunOptions {
            record_every: Some(1),
            ..RunOptions::default()
        },
    )
    .expect("simulate");
    (r, ts.expect("time series"))
}

/// Column of a time series; panics with the name if missing.
pub fn col(ts: &TimeSeries, name: &str) -> Vec<f64> {
    ts.column(name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

/// Value of a column at time t (nearest sample).
pub fn at(ts: &TimeSeries, name: &str, t: f64) -> f64 {
    let time = col(ts, "time_s");
    let v = col(ts, name);
    let i = time
        .iter()
        .position(|&x| x >= t - 1e-9)
        .unwrap_or(time.len() - 1);
    v[i]
}

/// Times of upward zero crossings of x (linear interpolation).
pub fn upward_crossings(t: &[f64], x: &[f64]) -> Vec<f64> {
    let mut out = Vec::new();
    for i in 1..x.len() {
        if x[i - 1] < 0.0 && x[i] >= 0.0 {
            let f = -x[i - 1] / (x[i] - x[i - 1]);
            out.push(t[i - 1] + f * (t[i] - t[i - 1]));
        }
    }
    out
}

/// Damped frequency (Hz) and damping ratio of a free decay x(t) (from
/// rest at a displaced position), from successive peaks.
pub fn free_decay(t: &[f64], x: &[f64]) -> (f64, f64) {
    // Peaks of |x| with alternating sign: half-period spacing.
    let mut peaks: Vec<(f64, f64)> = Vec::new();
    for i in 1..x.len() - 1 {
        if (x[i] > x[i - 1] && x[i] >= x[i + 1]) || (x[i] < x[i - 1] && x[i] <= x[i + 1]) {
            // Parabola through the three samples (uniform spacing).
            let (a, b, c) = (x[i - 1], x[i], x[i + 1]);
            let denom = a - 2.0 * b + c;
            let off = if denom != 0.0 {
                0.5 * (a - c) / denom
            } else {
                0.0
            };
            let dt = t[i + 1] - t[i];
            peaks.push((t[i] + off * dt, b - 0.25 * (a - c) * off));
        }
    }
    assert!(peaks.len() >= 3, "too few peaks: {peaks:?}");
    let half_period = (peaks[2].0 - peaks[0].0) / 2.0;
    let fd = 1.0 / (2.0 * half_period);
    // Logarithmic decrement over one full period.
    let delta = (peaks[0].1 / peaks[2].1).abs().ln();
    let zeta = delta / (4.0 * std::f64::consts::PI * std::f64::consts::PI + delta * delta).sqrt();
    (fd, zeta)
}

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
