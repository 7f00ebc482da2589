//! The topology search (`isdlab optimize --networks`): an island gives
//! exactly the bytes of a separate `optimize --topology EXPR --seed S` run
//! on the cpu backend; shards merge to exactly the unsharded search; a
//! killed search resumes to the same bytes; a resume of another search is
//! refused before anything is written.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::isdlab;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isdlab-search-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A short manoeuvre (1.5 s) so that the searches stay quick.
fn short_config() -> PathBuf {
    let path =
        std::env::temp_dir().join(format!("isdlab-search-{}-short.toml", std::process::id()));
    // Written aside and renamed into place: the tests run side by side,
    // and one must never read the file another is rewriting (a truncated
    // file is the default configuration).
    let aside = path.with_extension(format!("{:?}.tmp", std::thread::current().id()));
    std::fs::write(&aside, "[maneuver]\nduration_s = 1.5\n").unwrap();
    std::fs::rename(&aside, &path).unwrap();
    path
}

/// Every file under `dir` (recursively) with its bytes, by relative path.
fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).unwrap().to_string_lossy().to_string();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// The bytes with the wall time (the one value that differs between two
/// runs of the same search) blanked.
fn without_wall_time(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes)
        .lines()
        .map(|l| {
            if l.trim_start().starts_with("\"wall_time_s\"") {
                "\"wall_time_s\": _".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn assert_same_trees(a: &Path, b: &Path, what: &str) {
    let (ta, tb) = (tree(a), tree(b));
    assert_eq!(
        ta.keys().collect::<Vec<_>>(),
        tb.keys().collect::<Vec<_>>(),
        "{what}: the file lists differ"
    );
    for (name, bytes) in &ta {
        let other = &tb[name];
        if name.ends_with("run.json") {
            assert_eq!(
                without_wall_time(bytes),
                without_wall_time(other),
                "{what}: {name}"
            );
        } else if name.ends_with(".isdlab-files") {
            // The manifest holds run.json's SHA-256, which its wall time
            // changes.
            let listed = |b: &[u8]| -> Vec<String> {
                String::from_utf8_lossy(b)
                    .lines()
                    .filter(|l| !l.ends_with("  run.json"))
                    .map(str::to_string)
                    .collect()
            };
            assert_eq!(listed(bytes), listed(other), "{what}: {name}");
        } else {
            assert!(bytes == other, "{what}: {name} differs");
        }
    }
}

const NETWORKS: &str = "b=1,k=1,c=1";

/// The arguments of the tests' search into `out` (b=1,k=1,c=1, pop 8,
/// 3 generations, seed 5, the short manoeuvre), with flags replaced by
/// `set` and `extra` appended.
fn search_args(out: &Path, set: &[(&str, &str)], extra: &[&str]) -> Vec<String> {
    let config = short_config();
    let mut args: Vec<String> = [
        "optimize",
        "--networks",
        NETWORKS,
        "--pop",
        "8",
        "--gens",
        "3",
        "--seed",
        "5",
        "--config",
        config.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for (flag, value) in set {
        let k = args
            .iter()
            .position(|a| a == flag)
            .expect("a flag of the search");
        args[k + 1] = value.to_string();
    }
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

fn run(args: &[String]) -> (i32, String, String) {
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    isdlab(&a)
}

fn search(out: &Path, extra: &[&str]) -> (i32, String, String) {
    run(&search_args(out, &[], extra))
}

/// Runs `isdlab optimize --topology TOPOLOGY --seed S` with the island's
/// seed and the search's `settings`, and asserts that its files are the
/// island's, byte for byte (run.json but its wall time).
fn assert_island_is_a_separate_run(
    search: &Path,
    row: &BTreeMap<String, String>,
    topology: &str,
    settings: &[&str],
) {
    let alone = tmp(&format!("alone-{}", row["id"]));
    let mut args = vec![
        "optimize",
        "--topology",
        topology,
        "--seed",
        &row["island_seed"],
    ];
    args.extend(settings);
    args.extend(["--out", alone.to_str().unwrap(), "--quiet"]);
    let (code, _, err) = isdlab(&args);
    assert_eq!(code, 0, "{err}");
    let island = search.join("networks").join(&row["id"]);
    assert_same_trees(&island, &alone, &format!("island {topology} {settings:?}"));
    let _ = std::fs::remove_dir_all(&alone);
}

fn csv_rows(path: &Path) -> Vec<BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            header
                .iter()
                .zip(l.split(','))
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

#[test]
fn every_island_gives_the_bytes_of_a_separate_run_with_its_seed() {
    let dir = tmp("islands");
    let (code, stdout, err) = search(&dir, &[]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("12 networks"), "{stdout}");
    let rows = csv_rows(&dir.join("networks.csv"));
    assert_eq!(rows.len(), 12, "b=1,k=1,c=1 with support lists 12 networks");
    let presets: Vec<&str> = rows
        .iter()
        .map(|r| r["preset"].as_str())
        .filter(|p| !p.is_empty())
        .collect();
    assert_eq!(presets.len(), 9, "passive and L1–L8 each once: {presets:?}");
    // Three islands, each against its own separate run: one preset, one
    // network that is no preset, and the one with the fewest parameters.
    let config = short_config();
    let chosen: Vec<&BTreeMap<String, String>> = ["L4", "", "passive"]
        .iter()
        .filter_map(|p| rows.iter().find(|r| r["preset"] == *p))
        .collect();
    assert_eq!(chosen.len(), 3);
    for row in chosen {
        let settings = [
            "--pop",
            "8",
            "--gens",
            "3",
            "--config",
            config.to_str().unwrap(),
        ];
        assert_island_is_a_separate_run(&dir, row, &row["expression"], &settings);
    }
    // The search-wide files are there and agree with the islands.
    for f in [
        "combined_pareto.csv",
        "history.csv",
        "run.json",
        "search.json",
        "combined_pareto.png",
        "hypervolume.png",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let history = csv_rows(&dir.join("history.csv"));
    assert_eq!(history.len(), 12 * 3, "one row per network and generation");
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["networks"], 12);
    assert_eq!(run["lanes_per_generation"], 12 * 8);
    assert_eq!(run["evaluations"], 12 * 8 * 3);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn shards_merge_to_exactly_the_unsharded_search() {
    let whole = tmp("whole");
    assert_eq!(search(&whole, &[]).0, 0);
    let mut shards = Vec::new();
    for i in 1..=3 {
        let d = tmp(&format!("shard-{i}"));
        let (code, _, err) = search(&d, &["--shard", &format!("{i}/3")]);
        assert_eq!(code, 0, "{err}");
        shards.push(d);
    }
    // An island of shard 2 as a crash part-way through its commit leaves
    // it: the merge that reads it finishes the commit first.
    let island = std::fs::read_dir(shards[1].join("networks"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .min()
        .expect("an island");
    let staged = common::cut_commit_short(&island, "checkpoint.json");
    let merged = tmp("merged");
    // Shards in any order.
    let (code, _, err) = isdlab(&[
        "merge",
        shards[2].to_str().unwrap(),
        shards[0].to_str().unwrap(),
        shards[1].to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_same_trees(&whole, &merged, "merged against whole");
    assert!(island.join("checkpoint.json").exists() && !island.join(&staged).exists());
    assert!(!island.join(isdlab::files::JOURNAL).exists());
    // A missing shard, a shard given twice and a shard of another search
    // are refused.
    let (code, _, err) = isdlab(&[
        "merge",
        shards[0].to_str().unwrap(),
        shards[1].to_str().unwrap(),
        "--out",
        tmp("m2").to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("missing shard(s) 3/3"), "{err}");
    let (code, _, err) = isdlab(&[
        "merge",
        shards[0].to_str().unwrap(),
        shards[0].to_str().unwrap(),
        shards[1].to_str().unwrap(),
        "--out",
        tmp("m3").to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("given twice"), "{err}");
    let other = tmp("other-shard");
    let (code, _, err) = run(&search_args(
        &other,
        &[("--seed", "6")],
        &["--shard", "3/3"],
    ));
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = isdlab(&[
        "merge",
        shards[0].to_str().unwrap(),
        shards[1].to_str().unwrap(),
        other.to_str().unwrap(),
        "--out",
        tmp("m4").to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("another search"), "{err}");
    for d in shards.iter().chain([&whole, &merged, &other]) {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_search_resumed_from_any_generation_and_any_mix_of_islands_gives_the_same_bytes() {
    let whole = tmp("resume-whole");
    assert_eq!(search(&whole, &[]).0, 0);
    // Stopped after generation 1 (as --gens 1), then resumed to 3.
    let part = tmp("resume-part");
    let first = |out: &Path, gens: &str| run(&search_args(out, &[("--gens", gens)], &[]));
    assert_eq!(first(&part, "1").0, 0);
    // A kill between two islands' checkpoints leaves islands one
    // generation apart: put two islands of a generation-2 search into it.
    let two = tmp("resume-two");
    assert_eq!(first(&two, "2").0, 0);
    let ids: Vec<String> = csv_rows(&whole.join("networks.csv"))
        .iter()
        .map(|r| r["id"].clone())
        .collect();
    for id in &ids[..2] {
        std::fs::copy(
            two.join("networks").join(id).join("checkpoint.json"),
            part.join("networks").join(id).join("checkpoint.json"),
        )
        .unwrap();
    }
    let (code, _, err) = search(&part, &["--resume"]);
    assert_eq!(code, 0, "{err}");
    assert_same_trees(&whole, &part, "resumed against whole");
    // Another population, seed or network list is refused, and the
    // directory is left as it was.
    let before = tree(&part);
    for (flag, value) in [
        ("--pop", "10"),
        ("--seed", "6"),
        ("--networks", "b=1,k=1,c=0"),
    ] {
        let (code, _, err) = run(&search_args(&part, &[(flag, value)], &["--resume"]));
        assert_ne!(code, 0, "{flag} {value} resumed: {err}");
        assert!(
            err.contains("search.json") || err.contains("checkpoint"),
            "{flag}: {err}"
        );
        assert!(
            tree(&part) == before,
            "{flag} {value}: the refused resume changed the directory"
        );
    }
    for d in [whole, part, two] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn bad_search_input_is_named() {
    let out = tmp("bad");
    for (args, needle) in [
        (vec!["optimize", "--networks", "b=10", "--out"], "b"),
        (vec!["optimize", "--networks", "L4,L9", "--out"], "L9"),
        (
            vec!["optimize", "--networks", "L4,K | b1 - (k1 | c1)", "--out"],
            "same network",
        ),
        (
            vec!["optimize", "--networks", "L4", "--topology", "L4", "--out"],
            "--topology",
        ),
        (
            vec!["optimize", "--topology", "L4", "--shard", "1/2", "--out"],
            "--shard",
        ),
        (
            vec!["optimize", "--networks", "L4", "--shard", "3/2", "--out"],
            "--shard",
        ),
        (
            vec!["optimize", "--networks", "b=3,k=4,c=4", "--out"],
            "10000",
        ),
    ] {
        let mut a = args.clone();
        a.push(out.to_str().unwrap());
        let (code, _, err) = isdlab(&a);
        assert_eq!(code, 2, "{a:?}: {err}");
        assert!(
            err.contains(needle),
            "{a:?}: '{err}' should name '{needle}'"
        );
        assert!(!out.exists(), "{a:?} wrote {}", out.display());
    }
}

#[test]
fn the_networks_listing_names_every_preset_once_and_counts_last() {
    let (code, stdout, err) = isdlab(&["networks", "--elements", "b=1,k=1,c=1", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let nets = v["networks"].as_array().unwrap();
    assert_eq!(v["count"], nets.len());
    assert_eq!(nets.len(), 12);
    assert!(
        stdout
            .trim_end()
            .trim_end_matches('}')
            .trim_end()
            .ends_with("\"count\": 12"),
        "{stdout}"
    );
    for preset in ["passive", "L1", "L2", "L3", "L4", "L5", "L6", "L7", "L8"] {
        let n = nets.iter().filter(|n| n["preset"] == preset).count();
        assert_eq!(n, 1, "{preset}");
    }
    // The listed states are the engine's realisation orders: L4 has 2
    // (two poles of the strictly proper part after K/s).
    let l4 = nets.iter().find(|n| n["preset"] == "L4").unwrap();
    assert_eq!(l4["states"], 2);
    assert_eq!(l4["expression"], "K | b1 - (k1 | c1)");
    // The table ends with the count; the CSV is one table.
    let (code, stdout, _) = isdlab(&["networks", "--elements", "k=2,c=1"]);
    assert_eq!(code, 0);
    assert!(
        stdout.trim_end().ends_with("with the supporting spring K"),
        "{stdout}"
    );
    assert!(
        stdout
            .trim_end()
            .lines()
            .last()
            .unwrap()
            .starts_with("3 networks"),
        "{stdout}"
    );
    let (code, stdout, _) = isdlab(&["networks", "--elements", "k=2,c=1", "--no-support", "--csv"]);
    assert_eq!(code, 0);
    assert_eq!(stdout.lines().count(), 1 + 6, "{stdout}");
    assert!(stdout.starts_with("id,expression,preset,states,elements,parameters\n"));
    for (args, needle) in [
        (vec!["networks", "--elements", "b=10"], "b"),
        (vec!["networks", "--elements", "x=1"], "x"),
        (vec!["networks", "--elements", "b=2,k=3,c=3"], "10332"),
        (vec!["networks", "--elements", "b=2,k=3,c=3"], "raise --max"),
        (
            vec![
                "networks",
                "--elements",
                "b=1",
                "--max",
                "18446744073709551615",
            ],
            "--max 18446744073709551615 is out of range: allowed 1 to 500000",
        ),
        (
            vec!["networks", "--elements", "b=1", "--max", "0"],
            "--max 0",
        ),
        // The flag the user typed, not another command's.
        (
            vec![
                "optimize",
                "--networks",
                "b=9,k=9,c=9",
                "--out",
                "/nonexistent/x",
            ],
            "--networks b=9,k=9,c=9 gives",
        ),
        (
            vec!["optimize", "--networks", "b=x", "--out", "/nonexistent/x"],
            "--networks: element budget",
        ),
        (
            vec!["bench", "--networks", "b=9,k=9,c=9", "--lanes", "2"],
            "--networks b=9,k=9,c=9 gives",
        ),
    ] {
        let (code, _, err) = isdlab(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(
            args.contains(&"--elements") || !err.contains("--elements"),
            "{args:?} names a flag the user did not type: {err}"
        );
    }
}

/// A listing's memory is bounded by what it refuses at: under a 1 GiB
/// address-space limit, the largest budget with the largest `--max` is
/// refused at once (its count is computed first; nothing is listed), and a
/// listing within the bound completes.
#[test]
fn a_huge_listing_is_refused_within_1_gib() {
    use std::os::unix::process::CommandExt;
    let limited = |args: &[&str]| {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_isdlab"));
        cmd.args(args);
        // SAFETY: setrlimit is async-signal-safe; the closure allocates
        // nothing.
        unsafe {
            cmd.pre_exec(|| {
                let gib = 1u64 << 30;
                let lim = libc::rlimit {
                    rlim_cur: gib as libc::rlim_t,
                    rlim_max: gib as libc::rlim_t,
                };
                if libc::setrlimit(libc::RLIMIT_AS, &lim) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
        cmd.output().expect("isdlab under a 1 GiB limit")
    };
    let out = limited(&["networks", "--elements", "b=9,k=9,c=9", "--max", "500000"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("2713644288842814548 networks"), "{err}");
    let out = limited(&[
        "networks",
        "--elements",
        "b=2,k=3,c=3",
        "--max",
        "500000",
        "--csv",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).lines().count(),
        1 + 10332
    );
}

#[test]
fn the_slurm_script_of_a_search_runs_its_shards_and_resumes_requeued_tasks() {
    let out = tmp("slurm");
    let (code, script, err) = isdlab(&[
        "slurm-script",
        "--command",
        "optimize",
        "--shards",
        "4",
        "--out",
        out.to_str().unwrap(),
        "--",
        "--networks",
        "b=1,k=2,c=2",
        "--pop",
        "16",
        "--gens",
        "5",
        "--backend",
        "cpu",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(script.contains("#SBATCH --array=1-4\n"), "{script}");
    assert!(
        script.contains("if [ -f \"$OUT/search.json\" ]; then RESUME=--resume; fi"),
        "{script}"
    );
    assert!(
        script.contains(" optimize --networks b=1,k=2,c=2 --pop 16 --gens 5 --backend cpu --quiet --shard \"${SLURM_ARRAY_TASK_ID}/4\" --out \"$OUT\" $RESUME"),
        "{script}"
    );
    // The search's arguments are checked before the script is written.
    for (args, needle) in [
        (vec!["--networks", "b=12"], "b"),
        (vec!["--topology", "L4"], "--networks"),
        (vec!["--networks", "L4", "--shard", "1/2"], "--shard"),
    ] {
        let mut a = vec![
            "slurm-script",
            "--command",
            "optimize",
            "--shards",
            "2",
            "--out",
            out.to_str().unwrap(),
            "--",
        ];
        a.extend(args.iter());
        let (code, _, err) = isdlab(&a);
        assert_eq!(code, 2, "{a:?}: {err}");
        assert!(err.contains(needle), "{a:?}: {err}");
    }
    let (code, _, err) = isdlab(&[
        "slurm-script",
        "--command",
        "simulate",
        "--shards",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("--command simulate"), "{err}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn robust_islands_give_the_bytes_of_separate_robust_runs() {
    // Monte Carlo shares the batches too: over road realisations alone (one
    // batch per group of roads) and with a perturbed key (one batch per
    // realisation).
    let config = short_config();
    let list = "L6,K | b1 - (k1 | c1)";
    for mc in [
        vec!["--roads", "2"],
        vec![
            "--roads",
            "2",
            "--perturb",
            "vehicle.sprung_mass=normal:1410:70",
        ],
    ] {
        let dir = tmp("robust");
        let mut args = vec![
            "optimize",
            "--networks",
            list,
            "--pop",
            "6",
            "--gens",
            "2",
            "--seed",
            "9",
            "--config",
            config.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
            "--quiet",
        ];
        args.extend(mc.iter());
        let (code, _, err) = isdlab(&args);
        assert_eq!(code, 0, "{mc:?}: {err}");
        for row in csv_rows(&dir.join("networks.csv")) {
            let topology = if row["preset"] == "L6" {
                "L6".to_string()
            } else {
                row["expression"].clone()
            };
            let mut settings = vec![
                "--pop",
                "6",
                "--gens",
                "2",
                "--config",
                config.to_str().unwrap(),
            ];
            settings.extend(mc.iter());
            assert_island_is_a_separate_run(&dir, &row, &topology, &settings);
            let island = dir.join("networks").join(&row["id"]);
            let header = std::fs::read_to_string(island.join("pareto.csv")).unwrap();
            assert!(
                header
                    .lines()
                    .next()
                    .unwrap()
                    .contains("sws_rms_sd,design,params"),
                "{header}"
            );
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn a_killed_search_resumes_to_the_bytes_of_an_uninterrupted_one() {
    let set = [("--gens", "8")];
    let whole = tmp("kill-whole");
    assert_eq!(run(&search_args(&whole, &set, &[])).0, 0);
    let mut tested = Vec::new();
    for kill_at in [2usize, 5] {
        let dir = tmp(&format!("kill-{kill_at}"));
        let args = search_args(&dir, &set, &[]);
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_isdlab"))
            .args(&args[..])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("spawn");
        let started = std::time::Instant::now();
        let generation = || {
            std::fs::read_to_string(dir.join("search.json"))
                .ok()
                .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
                .and_then(|v| v["generation"].as_u64())
                .unwrap_or(0) as usize
        };
        while generation() < kill_at
            && child.try_wait().ok().flatten().is_none()
            && started.elapsed() < std::time::Duration::from_secs(60)
        {
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        let _ = child.kill();
        let _ = child.wait();
        if dir.join("networks.csv").exists() {
            continue; // finished before the kill
        }
        let (code, _, err) = run(&search_args(&dir, &set, &["--resume"]));
        assert_eq!(code, 0, "killed at {}: {err}", generation());
        assert_same_trees(&whole, &dir, &format!("killed at generation {kill_at}"));
        tested.push(kill_at);
        let _ = std::fs::remove_dir_all(&dir);
    }
    assert!(
        !tested.is_empty(),
        "every search finished before it could be killed"
    );
    let _ = std::fs::remove_dir_all(&whole);
}
