//! A real single-node Slurm cluster (tests/common/slurm.rs) runs a job
//! array submitted with `sbatch --wait`. Under CI (CI=true) a missing
//! Slurm/MUNGE installation fails the test; elsewhere it says loudly that
//! it was skipped.

mod common;

use std::fs;
use std::time::Instant;

use common::slurm::{missing_prerequisite, Cluster};

/// None (skipped) when Slurm cannot run here, outside CI only.
fn cluster() -> Option<Cluster> {
    if let Some(why) = missing_prerequisite() {
        assert!(!common::under_ci(), "CI: no Slurm test cluster: {why}");
        eprintln!("SKIPPED (no Slurm test cluster): {why}");
        return None;
    }
    Some(Cluster::start().unwrap_or_else(|e| panic!("start the Slurm cluster: {e}")))
}

#[test]
fn a_four_task_array_runs_on_a_real_single_node_cluster() {
    let Some(mut cluster) = cluster() else {
        return;
    };
    println!(
        "slurm: start to idle {:.2} s ({} CPUs, {})",
        cluster.start_to_idle.as_secs_f64(),
        cluster.cpus(),
        cluster.dir().display()
    );

    let work = cluster.dir().join("work");
    fs::create_dir(&work).expect("workdir");
    fs::create_dir(work.join("out")).expect("out dir");
    let script = work.join("array.sh");
    fs::write(
        &script,
        "#!/bin/sh\n\
         #SBATCH --array=0-3\n\
         #SBATCH --job-name=isdlab-array\n\
         echo \"$SLURM_ARRAY_TASK_ID\" > \"out/task-$SLURM_ARRAY_TASK_ID.txt\"\n",
    )
    .expect("script");

    let t0 = Instant::now();
    let stdout = cluster
        .sbatch_wait(&script, &work)
        .unwrap_or_else(|e| panic!("{e}"));
    let waited = t0.elapsed();
    println!(
        "slurm: sbatch --wait of a 4-task array took {:.2} s ({})",
        waited.as_secs_f64(),
        stdout.trim()
    );
    assert!(stdout.contains("Submitted batch job"), "{stdout}");

    for task in 0..4 {
        let path = work.join(format!("out/task-{task}.txt"));
        let text = fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("{}: {e}\n{}", path.display(), cluster.log_tails()));
        assert_eq!(text.trim(), task.to_string(), "{}", path.display());
    }
    let extra: Vec<_> = fs::read_dir(work.join("out"))
        .expect("out dir")
        .map(|e| e.expect("entry").file_name())
        .collect();
    assert_eq!(extra.len(), 4, "only the 4 task files: {extra:?}");

    let t1 = Instant::now();
    cluster.stop().expect("clean stop");
    println!("slurm: stop took {:.2} s", t1.elapsed().as_secs_f64());
}

#[test]
fn a_scan_sharded_over_a_slurm_job_array_merges_to_the_unsharded_scan() {
    let Some(mut cluster) = cluster() else {
        return;
    };
    let work = cluster.dir().join("scan");
    fs::create_dir(&work).expect("workdir");
    let bin = env!("CARGO_BIN_EXE_isdlab");
    let scan_args = [
        "--inertance",
        "0:5000:11",
        "--topology",
        "passive,L4,L6",
        "--roads",
        "2",
        "--backend",
        "cpu",
        "--duration",
        "1",
    ];
    let whole = work.join("whole");
    let t = Instant::now();
    let mut a = vec!["scan", "--quiet"];
    a.extend(scan_args);
    a.extend(["--out", whole.to_str().unwrap()]);
    let (code, _, err) = common::isdlab(&a);
    assert_eq!(code, 0, "{err}");
    let unsharded_s = t.elapsed().as_secs_f64();

    let shards = work.join("shards");
    let script = work.join("job.sh");
    let mut a = vec![
        "slurm-script",
        "--shards",
        "4",
        "--out",
        shards.to_str().unwrap(),
        "--isdlab",
        bin,
        "--write",
        script.to_str().unwrap(),
        "--",
    ];
    a.extend(scan_args);
    let (code, _, err) = common::isdlab(&a);
    assert_eq!(code, 0, "{err}");
    fs::create_dir_all(&shards).expect("shards dir");
    let t = Instant::now();
    let stdout = cluster
        .sbatch_wait(&script, &work)
        .unwrap_or_else(|e| panic!("{e}"));
    let array_s = t.elapsed().as_secs_f64();
    assert!(stdout.contains("Submitted batch job"), "{stdout}");

    let merged = work.join("merged");
    let dirs: Vec<String> = (1..=4)
        .map(|i| shards.join(format!("shard-{i}")).display().to_string())
        .collect();
    let mut a = vec!["merge"];
    a.extend(dirs.iter().map(String::as_str));
    a.extend(["--out", merged.to_str().unwrap()]);
    let t = Instant::now();
    let (code, _, err) = common::isdlab(&a);
    assert_eq!(code, 0, "{err}\n{}", cluster.log_tails());
    let merge_s = t.elapsed().as_secs_f64();
    for f in ["scan.csv", "samples.csv"] {
        let (w, m) = (
            fs::read(whole.join(f)).expect(f),
            fs::read(merged.join(f)).expect(f),
        );
        assert!(
            w == m,
            "{f} of the merged shards differs from the unsharded scan"
        );
    }
    let strip = |p: std::path::PathBuf| {
        let mut v: serde_json::Value =
            serde_json::from_str(&fs::read_to_string(p).expect("scan.json")).expect("json");
        v["wall_time_s"] = serde_json::Value::Null;
        v
    };
    assert_eq!(
        strip(whole.join("scan.json")),
        strip(merged.join("scan.json"))
    );
    println!(
        "slurm scan: unsharded {unsharded_s:.2} s; 4-task array with sbatch --wait {array_s:.2} s; merge {merge_s:.2} s"
    );
    cluster.stop().expect("clean stop");
}
