//! A scan of 1 000 000 points streams through bounded memory: the grid is
//! generated batch by batch and the rows go straight to disk.

mod common;

use std::io::Read;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The peak resident memory of a running process so far (VmHWM), kB.
fn peak_kb(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

#[test]
fn a_million_point_scan_runs_in_bounded_memory() {
    let out = std::env::temp_dir().join(format!("isdlab-scan-million-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let started = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_isdlab"))
        .args([
            "scan",
            "--backend",
            "cpu",
            "--quiet",
            "--grid",
            "bf=0:5000:1000,cf=500:4000:1000",
            "--topology",
            "L4",
            "--duration",
            "0.01",
            "--out",
        ])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn isdlab");
    let pid = child.id();
    let mut peak = 0u64;
    let status = loop {
        if let Some(kb) = peak_kb(pid) {
            peak = peak.max(kb);
        }
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    let _ = child.stderr.take().map(|mut e| e.read_to_string(&mut err));
    assert!(status.success(), "{err}");
    let wall = started.elapsed().as_secs_f64();
    // Rows on disk: the header and one per point.
    let mut rows = 0usize;
    let mut f = std::fs::File::open(out.join("scan.csv")).expect("scan.csv");
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = f.read(&mut buf).expect("read");
        if n == 0 {
            break;
        }
        rows += buf[..n].iter().filter(|&&b| b == b'\n').count();
    }
    let bytes = std::fs::metadata(out.join("scan.csv")).expect("size").len();
    println!(
        "1 000 000 points: {wall:.1} s, peak resident {:.1} MB, scan.csv {:.0} MB",
        peak as f64 / 1024.0,
        bytes as f64 / 1e6
    );
    assert_eq!(rows, 1_000_001);
    // Holding the rows would take far more than the CSV's 200 MB; the
    // stream needs a few batches, the binned plots and the binary.
    assert!(peak > 0 && peak < 64 * 1024, "peak resident {peak} kB");
    let _ = std::fs::remove_dir_all(&out);
}
