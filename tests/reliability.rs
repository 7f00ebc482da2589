//! Bad input never panics, never damages a run directory and always names
//! what is wrong; corrupt checkpoints are refused; a full disk changes
//! nothing; a killed optimisation resumes to the bytes of an uninterrupted
//! one; the parser, TOML loader and checkpoint loader survive random input.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use common::{isdlab, snapshot, zdt1, SmallDisk};
use isdlab::opt::nsga2::RunState;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isdlab-rel-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Every file of a directory with its bytes (absent: empty map).
fn copy_dir(from: &Path, to: &Path) {
    let _ = std::fs::remove_dir_all(to);
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

/// A finished zdt1 run to corrupt.
fn base_run() -> PathBuf {
    let dir = tmp("base");
    let (code, _, err) = zdt1(&dir, "8", "3", &[]);
    assert_eq!(code, 0, "{err}");
    dir
}

/// Resumes the base run's zdt1 optimisation in `dir` to `gens` generations.
fn resume_zdt1(dir: &Path, gens: &str) -> (i32, String, String) {
    zdt1(dir, "8", gens, &["--resume"])
}

/// The state `--resume` continues from (an unfinished run's
/// checkpoint.partial.json, else the finished run's checkpoint.json).
fn state(dir: &Path) -> RunState {
    let path = isdlab::opt::run::resume_checkpoint(dir);
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Writes a state back with a valid checksum, so that only the content
/// checks stand between it and a resume.
fn write_state(dir: &Path, s: &RunState) {
    let text = isdlab::opt::run::checkpoint_json(s).unwrap();
    std::fs::write(isdlab::opt::run::resume_checkpoint(dir), text).unwrap();
}

type Corruption = (&'static str, Box<dyn Fn(&Path)>, &'static str);

fn corruptions() -> Vec<Corruption> {
    let edit = |f: fn(&mut RunState)| -> Box<dyn Fn(&Path)> {
        Box::new(move |d: &Path| {
            let mut s = state(d);
            f(&mut s);
            write_state(d, &s);
        })
    };
    vec![
        (
            "empty population",
            edit(|s| s.population.clear()),
            "individuals for a population of 8",
        ),
        (
            "short x",
            edit(|s| {
                s.population[0].x.pop();
            }),
            "individual 0 has",
        ),
        (
            "long f",
            edit(|s| s.population[1].f.push(1.0)),
            "individual 1 has",
        ),
        (
            "NaN objective",
            edit(|s| s.population[2].f[0] = f64::NAN),
            "objective 0 = NaN",
        ),
        (
            "huge objective",
            edit(|s| s.population[2].f[1] = 1e300),
            "objective 1 = 1000000",
        ),
        (
            "x out of bounds",
            edit(|s| s.population[3].x[0] = 7.0),
            "outside the bounds",
        ),
        (
            "generation 10^18",
            edit(|s| s.generation = 1_000_000_000_000_000_000),
            "generation 1000000000000000000",
        ),
        ("generation 0", edit(|s| s.generation = 0), "generation 0"),
        (
            "empty reference point",
            edit(|s| s.reference_point.clear()),
            "reference point",
        ),
        (
            "empty history",
            edit(|s| s.history.clear()),
            "history has 0 rows",
        ),
        (
            "wrong cv",
            edit(|s| s.population[0].cv = 5.0),
            "violation 5",
        ),
        (
            "bad rng position",
            edit(|s| s.rng_word_pos = "x".into()),
            "rng_word_pos",
        ),
        (
            "evaluations",
            edit(|s| s.evaluations = 1_000_000),
            "evaluations",
        ),
        (
            "edited without its checksum",
            Box::new(|d: &Path| {
                let text = std::fs::read_to_string(d.join("checkpoint.json")).unwrap();
                let text = text.replacen("\"generation\":3", "\"generation\":2", 1);
                std::fs::write(d.join("checkpoint.json"), text).unwrap();
            }),
            "checksum",
        ),
        (
            "cut short",
            Box::new(|d: &Path| {
                let text = std::fs::read(d.join("checkpoint.json")).unwrap();
                std::fs::write(d.join("checkpoint.json"), &text[..text.len() / 2]).unwrap();
            }),
            "EOF",
        ),
        (
            "not JSON",
            Box::new(|d: &Path| {
                std::fs::write(d.join("checkpoint.json"), b"\x00\xffgarbage").unwrap()
            }),
            "checkpoint",
        ),
        (
            "missing",
            Box::new(|d: &Path| std::fs::remove_file(d.join("checkpoint.json")).unwrap()),
            "checkpoint.json",
        ),
    ]
}

#[test]
fn corrupt_checkpoints_are_refused_and_the_run_directory_is_left_untouched() {
    let base = base_run();
    let mut cases = 0;
    for (name, corrupt, needle) in corruptions() {
        let dir = tmp(&format!("corrupt-{}", name.replace(' ', "-")));
        copy_dir(&base, &dir);
        corrupt(&dir);
        let before = snapshot(&dir);
        let (code, _, err) = resume_zdt1(&dir, "6");
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.contains(needle), "{name}: {err}");
        assert_eq!(snapshot(&dir), before, "{name}: the directory changed");
        let _ = std::fs::remove_dir_all(&dir);
        cases += 1;
    }
    // A lower --gens than the checkpoint's generation is refused too.
    let dir = tmp("lower-gens");
    copy_dir(&base, &dir);
    let before = snapshot(&dir);
    let (code, _, err) = resume_zdt1(&dir, "2");
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--gens 2 must be at least"), "{err}");
    assert_eq!(snapshot(&dir), before);
    println!("{} corrupt checkpoints refused", cases + 1);
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn a_refused_resume_of_the_suspension_problem_leaves_passive_json_alone() {
    let dir = tmp("passive");
    let o = dir.to_str().unwrap();
    let (code, _, err) = isdlab(&[
        "optimize",
        "--topology",
        "L4",
        "--pop",
        "8",
        "--gens",
        "2",
        "--out",
        o,
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let before = snapshot(&dir);
    let (code, _, err) = isdlab(&[
        "optimize",
        "--topology",
        "L4",
        "--pop",
        "8",
        "--gens",
        "3",
        "--out",
        o,
        "--quiet",
        "--resume",
        "--road-seed",
        "7",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("another configuration, road seed"), "{err}");
    assert_eq!(
        snapshot(&dir),
        before,
        "passive.json and the rest unchanged"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_across_every_command_is_exit_2_naming_the_field_and_writes_nothing() {
    let out = tmp("bad-out");
    let o = out.to_str().unwrap().to_string();
    let toml = |name: &str, text: &str| {
        let p = std::env::temp_dir().join(format!("isdlab-rel-{}-{name}.toml", std::process::id()));
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let unknown_key = toml("unknown", "[vehicle]\nsprung_mas = 1400\n");
    let bad_value = toml("badvalue", "[vehicle]\nsprung_mass = -5\n");
    let bad_syntax = toml("syntax", "[vehicle\nsprung_mass = 1\n");
    let wrong_type = toml("type", "[maneuver]\nspeed = \"fast\"\n");
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<String>>();
    // slurm-script of 2 shards into `o` with these flags.
    let slurm_of = |n: &str, v: &[&str]| {
        let mut a = s(&["slurm-script", "--shards", n, "--out", &o]);
        a.extend(s(v));
        a
    };
    let slurm = |v: &[&str]| slurm_of("2", v);
    let cases: Vec<(Vec<String>, &str)> = vec![
        (s(&["simulate", "--dt", "0"]), "integrator.dt"),
        (s(&["simulate", "--dt", "1"]), "integrator.dt"),
        (s(&["simulate", "--duration", "0"]), "duration"),
        (s(&["simulate", "--speed=-5"]), "maneuver.speed"),
        (s(&["simulate", "--speed", "nan"]), "speed"),
        (s(&["simulate", "--topology", "L9"]), "--topology"),
        (s(&["simulate", "--topology", "k | "]), "--topology"),
        (s(&["simulate", "--topology", "((((k"]), "--topology"),
        (s(&["simulate", "--params", "cf"]), "--params"),
        (s(&["simulate", "--params", "cf=abc"]), "--params"),
        (s(&["simulate", "--params", "cf=-1"]), "--params"),
        (s(&["simulate", "--params", "zz=1"]), "zz"),
        (s(&["simulate", "--params", "cf=1e99"]), "cf"),
        (s(&["simulate", "--road-class", "Z"]), "road"),
        (s(&["simulate", "--maneuver", "loop"]), "maneuver"),
        (s(&["simulate", "--backend", "tpu"]), "--backend"),
        (s(&["simulate", "--every", "0"]), "--every"),
        (s(&["simulate", "--road-frame", "sideways"]), "frame"),
        (s(&["simulate", "--fade-in", "-1"]), "fade"),
        (s(&["simulate", "--gd-n0", "-1"]), "gd_n0"),
        (s(&["simulate", "--metrics-start", "-1"]), "metrics.start_s"),
        (
            s(&["simulate", "--metrics-start", "100"]),
            "metrics.start_s",
        ),
        (s(&["simulate", "--roads", "0"]), "--roads"),
        (s(&["simulate", "--perturb", "vehicle.h1"]), "--perturb"),
        (
            s(&["simulate", "--perturb", "vehicle.h1=beta:1:2"]),
            "unknown distribution",
        ),
        (
            s(&["simulate", "--perturb", "vehicle.nothing=normal:1:1"]),
            "vehicle.nothing",
        ),
        (s(&["simulate", "--compare", "L10"]), "--compare"),
        (
            s(&["simulate", "--params", "=5"]),
            "--params: '=5' has no NAME",
        ),
        (
            s(&["simulate", "--dt", "0.01", "--duration", "0.005"]),
            "shorter than one step",
        ),
        (
            s(&["simulate", "--dt", "0.003", "--duration", "1"]),
            "give 0.999 or 1.002 s",
        ),
        (
            s(&["simulate", "--config", "/nonexistent.toml"]),
            "/nonexistent.toml",
        ),
        (
            vec!["simulate".into(), "--config".into(), unknown_key.clone()],
            "sprung_mas",
        ),
        (
            vec!["simulate".into(), "--config".into(), bad_value.clone()],
            "vehicle.sprung_mass",
        ),
        (
            vec!["simulate".into(), "--config".into(), bad_syntax.clone()],
            "config file",
        ),
        (
            vec!["simulate".into(), "--config".into(), wrong_type.clone()],
            "speed",
        ),
        (s(&["topology", "b - - k"]), "expected"),
        (s(&["topology", ""]), "empty"),
        (s(&["topology", "L4", "--params", "K=-1"]), "K"),
        (s(&["topology", "L4", "--params", "q=1"]), "q"),
        (s(&["bench", "--threads", "0"]), "--threads"),
        (s(&["bench", "--threads", "10000"]), "--threads"),
        (s(&["bench", "--lanes", ""]), "--lanes"),
        (s(&["bench", "--lanes", "0"]), "--lanes"),
        (s(&["bench", "--lanes", "16,x"]), "--lanes"),
        (s(&["bench", "--repeat", "0"]), "--repeat"),
        (s(&["bench", "--backend", "fpga"]), "fpga"),
        (s(&["bench", "--maneuver", "hop"]), "maneuver"),
        (s(&["crosscheck", "--lanes", "1"]), "--lanes"),
        (s(&["crosscheck", "--road-class", "Z"]), "--road-class"),
        (s(&["crosscheck", "--ensemble", "4"]), "--ensemble"),
        (s(&["crosscheck", "--ensemble", "257"]), "--ensemble"),
        (
            vec![
                "optimize".into(),
                "--problem".into(),
                "zdt9".into(),
                "--out".into(),
                o.clone(),
            ],
            "zdt9",
        ),
        (
            vec!["optimize".into(), "--out".into(), o.clone()],
            "--problem",
        ),
        (
            vec![
                "optimize".into(),
                "--problem".into(),
                "zdt1".into(),
                "--topology".into(),
                "L4".into(),
                "--out".into(),
                o.clone(),
            ],
            "not both",
        ),
        (
            vec![
                "optimize".into(),
                "--problem".into(),
                "zdt1".into(),
                "--pop".into(),
                "2".into(),
                "--out".into(),
                o.clone(),
            ],
            "--pop",
        ),
        (
            vec![
                "optimize".into(),
                "--problem".into(),
                "zdt1".into(),
                "--gens".into(),
                "0".into(),
                "--out".into(),
                o.clone(),
            ],
            "--gens",
        ),
        (
            vec![
                "optimize".into(),
                "--problem".into(),
                "zdt1".into(),
                "--sbx-prob".into(),
                "2".into(),
                "--out".into(),
                o.clone(),
            ],
            "sbx_prob",
        ),
        (
            vec![
                "optimize".into(),
                "--problem".into(),
                "zdt1".into(),
                "--roads".into(),
                "3".into(),
                "--out".into(),
                o.clone(),
            ],
            "--roads",
        ),
        (
            vec![
                "optimize".into(),
                "--topology".into(),
                "L4".into(),
                "--backend".into(),
                "x".into(),
                "--out".into(),
                o.clone(),
            ],
            "--backend",
        ),
        (
            vec![
                "optimize".into(),
                "--topology".into(),
                "Lx".into(),
                "--out".into(),
                o.clone(),
            ],
            "--topology",
        ),
        (
            vec![
                "optimize".into(),
                "--topology".into(),
                "L4".into(),
                "--resume".into(),
                "--out".into(),
                o.clone(),
            ],
            "checkpoint",
        ),
        (
            vec!["scan".into(), "--out".into(), o.clone()],
            "--inertance",
        ),
        (
            vec![
                "scan".into(),
                "--inertance".into(),
                "0:1:0".into(),
                "--out".into(),
                o.clone(),
            ],
            "--inertance",
        ),
        (
            vec![
                "scan".into(),
                "--grid".into(),
                "bf=0:1".into(),
                "--out".into(),
                o.clone(),
            ],
            "--grid",
        ),
        (
            vec![
                "scan".into(),
                "--inertance".into(),
                "0:1:2".into(),
                "--shard".into(),
                "0/2".into(),
                "--out".into(),
                o.clone(),
            ],
            "--shard",
        ),
        (
            vec![
                "scan".into(),
                "--inertance".into(),
                "0:1:2".into(),
                "--threads".into(),
                "0".into(),
                "--out".into(),
                o.clone(),
            ],
            "--threads",
        ),
        (
            vec![
                "scan".into(),
                "--inertance".into(),
                "0:1:2".into(),
                "--resume".into(),
                "--out".into(),
                o.clone(),
            ],
            "no unfinished scan",
        ),
        (
            vec![
                "merge".into(),
                "/nonexistent-shard".into(),
                "--out".into(),
                o.clone(),
            ],
            "/nonexistent-shard",
        ),
        (
            vec![
                "slurm-script".into(),
                "--shards".into(),
                "0".into(),
                "--out".into(),
                o.clone(),
            ],
            "--shards",
        ),
        (
            vec![
                "slurm-script".into(),
                "--shards".into(),
                "2".into(),
                "--out".into(),
                o.clone(),
                "--".into(),
                "--out".into(),
                "x".into(),
            ],
            "--out is set by the script",
        ),
        // Each name once, no empty assignments, no wrapped seeds.
        (
            s(&["simulate", "--params", "kf=1000,kf=90000", "--out", &o]),
            "kf is given twice",
        ),
        (
            s(&["simulate", "--params", ",", "--out", &o]),
            "assignment 1 is empty",
        ),
        (
            s(&["simulate", "--params", "", "--out", &o]),
            "no NAME=VALUE",
        ),
        (
            s(&[
                "simulate",
                "--road-seed",
                "18446744073709551615",
                "--roads",
                "2",
                "--out",
                &o,
            ]),
            "--road-seed",
        ),
        (
            s(&[
                "simulate",
                "--roads",
                "2",
                "--perturb",
                "vehicle.sprung_mass=normal:1410:70",
                "--perturb",
                "vehicle.sprung_mass=normal:1400:10",
                "--out",
                &o,
            ]),
            "perturbed twice",
        ),
        (
            s(&[
                "simulate",
                "--roads",
                "2",
                "--perturb",
                "road.seed=normal:5:1",
                "--out",
                &o,
            ]),
            "integer key",
        ),
        (
            s(&[
                "simulate",
                "--roads",
                "2",
                "--perturb",
                "vehicle.sprung_mass=normal:1e308:1e308",
                "--out",
                &o,
            ]),
            "overflows",
        ),
        (
            s(&[
                "scan",
                "--grid",
                "bf=0:5000:3",
                "--params",
                "bf=100",
                "--out",
                &o,
            ]),
            "bf is set by --grid bf",
        ),
        (
            s(&[
                "scan",
                "--inertance",
                "0:5000:3",
                "--params",
                "br=100",
                "--out",
                &o,
            ]),
            "br is set by --inertance",
        ),
        (
            s(&[
                "scan",
                "--inertance",
                "0:5000:3",
                "--topology",
                "L4,L4",
                "--out",
                &o,
            ]),
            "L4 is listed twice",
        ),
        (
            s(&["topology", "L4", "--params", "K=1,K=2"]),
            "K is given twice",
        ),
        (s(&["topology", "L4", "--params", ""]), "no NAME=VALUE"),
        // The script's fields: validated, nothing of them runs.
        (slurm(&["--time", "99:99:99"]), "--time 99:99:99"),
        (slurm(&["--time", "abc"]), "--time abc"),
        (slurm(&["--cpus-per-task", "0"]), "--cpus-per-task 0"),
        (
            slurm_of("3", &["--max-parallel", "5"]),
            "--max-parallel 5 is out of range: allowed 1 to 3",
        ),
        (slurm_of("3", &["--max-parallel", "0"]), "allowed 1 to 3"),
        (slurm(&["--job-name", "x\ntouch /tmp/pwned"]), "--job-name"),
        (slurm(&["--partition", "a\nrm -rf ~"]), "--partition"),
        (slurm(&["--time", "1:00:00\nid"]), "--time"),
        (slurm(&["--isdlab", "/bin/isdlab\nid"]), "--isdlab"),
        (slurm(&["--write", "/tmp"]), "--write /tmp"),
        (
            s(&[
                "slurm-script",
                "--shards",
                "2",
                "--out",
                &format!("{o}\nid"),
            ]),
            "--out",
        ),
    ];
    assert!(cases.len() >= 60, "{} cases", cases.len());
    for (args, needle) in &cases {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, stdout, err) = isdlab(&a);
        assert_eq!(code, 2, "{a:?}: {err}{stdout}");
        assert!(
            err.contains(needle),
            "{a:?}: the message does not name '{needle}': {err}"
        );
        assert!(!err.contains("panicked"), "{a:?}: {err}");
        assert!(!out.exists(), "{a:?} wrote {}", out.display());
    }
    println!(
        "{} bad inputs, each exit 2 naming its field",
        cases.len() + corruptions().len() + 2
    );
    for p in [unknown_key, bad_value, bad_syntax, wrong_type] {
        let _ = std::fs::remove_file(p);
    }
}

#[test]
fn a_full_disk_changes_nothing_and_names_the_file() {
    let mnt = tmp("tmpfs");
    let Some(disk) = SmallDisk::mount(&mnt, "1m") else {
        eprintln!("SKIPPED (cannot mount a small tmpfs here): the full-disk cases");
        return;
    };
    let run = |args: &[&str]| isdlab(args);
    // A first, small result fits; a second, larger one does not.
    let out = mnt.join("sim");
    let (code, _, err) = run(&[
        "simulate",
        "--duration",
        "0.05",
        "--out",
        out.to_str().unwrap(),
        "--every",
        "50",
    ]);
    assert_eq!(code, 0, "{err}");
    let before = snapshot(&out);
    let (code, _, err) = run(&[
        "simulate",
        "--duration",
        "4",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains(out.to_str().unwrap()) && err.contains("No space left"),
        "{err}"
    );
    assert_eq!(snapshot(&out), before, "old results intact, no debris");
    // An optimisation's checkpoint on a disk filled to the last byte fails
    // naming the file.
    let opt = mnt.join("opt");
    std::fs::create_dir_all(&opt).unwrap();
    disk.fill_leaving(0);
    let (code, _, err) = run(&[
        "optimize",
        "--problem",
        "zdt1",
        "--pop",
        "400",
        "--gens",
        "2",
        "--out",
        opt.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("checkpoint.partial.json") && err.contains("No space left"),
        "{err}"
    );
    let debris: Vec<String> = snapshot(&opt)
        .into_keys()
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(debris.is_empty(), "{debris:?}");
}

#[test]
fn a_killed_optimisation_resumes_to_the_bytes_of_an_uninterrupted_one() {
    let args = [
        "optimize",
        "--problem",
        "zdt1",
        "--pop",
        "100",
        "--gens",
        "60",
        "--quiet",
        "--seed",
        "3",
    ];
    let whole = tmp("kill-whole");
    let mut a: Vec<&str> = args.to_vec();
    a.extend(["--out", whole.to_str().unwrap()]);
    assert_eq!(isdlab(&a).0, 0);
    let mut tested = Vec::new();
    for kill_at in [2usize, 17, 41] {
        let dir = tmp(&format!("kill-{kill_at}"));
        let mut child = Command::new(env!("CARGO_BIN_EXE_isdlab"))
            .args(args)
            .args(["--out", dir.to_str().unwrap()])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("spawn");
        let started = Instant::now();
        loop {
            let g = std::fs::read_to_string(dir.join("checkpoint.partial.json"))
                .ok()
                .and_then(|t| serde_json::from_str::<RunState>(&t).ok())
                .map(|s| s.generation)
                .unwrap_or(0);
            if g >= kill_at
                || child.try_wait().ok().flatten().is_some()
                || started.elapsed() > Duration::from_secs(60)
            {
                break;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        let _ = child.kill();
        let _ = child.wait();
        let g = state(&dir).generation;
        if g >= 60 {
            continue; // finished before the kill: nothing to test at this point
        }
        let mut a: Vec<&str> = args.to_vec();
        a.extend(["--out", dir.to_str().unwrap(), "--resume"]);
        let (code, _, err) = isdlab(&a);
        assert_eq!(code, 0, "kill at {g}: {err}");
        for f in ["pareto.csv", "population.csv", "history.csv"] {
            assert_eq!(
                std::fs::read(whole.join(f)).unwrap(),
                std::fs::read(dir.join(f)).unwrap(),
                "kill at generation {g}: {f}"
            );
        }
        let debris: Vec<String> = snapshot(&dir)
            .into_keys()
            .filter(|n| n.contains(".tmp"))
            .collect();
        assert!(debris.is_empty(), "kill at {g}: {debris:?}");
        tested.push(g);
        let _ = std::fs::remove_dir_all(&dir);
    }
    assert!(
        !tested.is_empty(),
        "every run finished before it could be killed"
    );
    println!("killed at generations {tested:?}, each resumed to the same bytes");
    let _ = std::fs::remove_dir_all(&whole);
}

/// A small deterministic generator for the fuzz inputs.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    fn pick<'a>(&mut self, items: &[&'a str]) -> &'a str {
        items[(self.next() as usize) % items.len()]
    }
}

fn fuzz(
    name: &str,
    budget: Duration,
    mut input: impl FnMut(&mut Lcg) -> String,
    mut call: impl FnMut(&str),
) {
    let mut rng = Lcg(0x5eed ^ name.len() as u64);
    let started = Instant::now();
    let mut n = 0u64;
    let mut slowest = Duration::ZERO;
    while started.elapsed() < budget {
        let text = input(&mut rng);
        let t = Instant::now();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| call(&text)));
        slowest = slowest.max(t.elapsed());
        assert!(r.is_ok(), "{name} panicked on {text:?}");
        assert!(
            t.elapsed() < Duration::from_secs(2),
            "{name} took {:?} on {text:?}",
            t.elapsed()
        );
        n += 1;
    }
    println!(
        "fuzz {name}: {n} inputs in {:.1} s ({:.0}/s), slowest {:.2} ms",
        budget.as_secs_f64(),
        n as f64 / budget.as_secs_f64(),
        slowest.as_secs_f64() * 1e3
    );
}

fn random_bytes(rng: &mut Lcg) -> String {
    let len = (rng.next() % 64) as usize;
    let bytes: Vec<u8> = (0..len).map(|_| (rng.next() & 0xff) as u8).collect();
    String::from_utf8_lossy(&bytes).to_string()
}

#[test]
fn the_parser_toml_loader_and_checkpoint_loader_survive_random_input() {
    let budget = Duration::from_secs(3);
    let expr_tokens = [
        "K", "k", "c", "b", "|", "-", "(", ")", " ", "L4", "x", "((", "))", "||", "--", "1",
    ];
    fuzz(
        "expression parser",
        budget,
        |rng| {
            if rng.next() % 4 == 0 {
                random_bytes(rng)
            } else {
                (0..(rng.next() % 40))
                    .map(|_| rng.pick(&expr_tokens))
                    .collect()
            }
        },
        |t| {
            if let Ok(n) = isdlab::model::network::parse(t) {
                let v =
                    isdlab::model::network::ElementValues::new(25_000.0, 20_000.0, 1500.0, 300.0);
                let _ = n.realise(&v);
            }
        },
    );
    let toml_tokens = [
        "[vehicle]\n",
        "[tire.fx]\n",
        "[road]\n",
        "[maneuver]\n",
        "sprung_mass = ",
        "mu = ",
        "class = ",
        "speed = ",
        "1.5",
        "-3",
        "1e999",
        "nan",
        "\"B\"",
        "true",
        "[",
        "]",
        "=",
        "\n",
        "# c\n",
        "kind = \"x\"\n",
        "duration_s = 0.0\n",
        "dt = 1e-9\n",
        "[integrator]\n",
        "{",
        "}",
        "[[x]]\n",
    ];
    fuzz(
        "TOML loader",
        budget,
        |rng| {
            if rng.next() % 4 == 0 {
                random_bytes(rng)
            } else {
                (0..(rng.next() % 30))
                    .map(|_| rng.pick(&toml_tokens))
                    .collect()
            }
        },
        |t| {
            if let Ok(c) = isdlab::config::Config::from_toml_str(t) {
                let _ = c.validate();
            }
        },
    );
    // The checkpoint loader: a real checkpoint with random edits.
    let base = base_run();
    let good = std::fs::read_to_string(base.join("checkpoint.json")).unwrap();
    let mut problem = isdlab::opt::problems::Benchmark::from_name("zdt1").unwrap();
    let settings = isdlab::opt::nsga2::Settings {
        pop_size: 8,
        generations: 6,
        seed: 1,
        ..Default::default()
    };
    let path = base.join("fuzz.json");
    let pieces = [
        "null", "[]", "{}", "-1", "1e308", "\"x\"", "0", "[1,2]", "true",
    ];
    fuzz(
        "checkpoint loader",
        budget,
        |rng| {
            let mut t = good.clone();
            for _ in 0..(1 + rng.next() % 3) {
                if t.is_empty() {
                    t.push_str(rng.pick(&pieces));
                }
                let at = (rng.next() as usize) % t.len();
                let at = (0..=at).rev().find(|&i| t.is_char_boundary(i)).unwrap_or(0);
                match rng.next() % 3 {
                    0 => t.truncate(at),
                    1 => t.insert_str(at, rng.pick(&pieces)),
                    _ => {
                        let end = (at + (rng.next() as usize % 12)).min(t.len());
                        let end = (end..=t.len())
                            .find(|&i| t.is_char_boundary(i))
                            .unwrap_or(t.len());
                        t.replace_range(at..end, rng.pick(&pieces));
                    }
                }
            }
            t
        },
        |t| {
            std::fs::write(&path, t).unwrap();
            if let Ok(s) = isdlab::opt::run::load_checkpoint(&path, &problem, &settings) {
                // Whatever passes the checks must resume and run.
                let mut n =
                    isdlab::opt::nsga2::Nsga2::resume(s).expect("a checked checkpoint resumes");
                n.step(&mut problem).expect("and runs");
            }
        },
    );
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn a_message_quotes_a_window_of_a_long_input_and_names_the_flag_of_a_bad_one() {
    use std::os::unix::ffi::OsStrExt;
    let deep = format!("{}k{}", "(".repeat(5000), ")".repeat(5000));
    let long = format!("{}x", "k+".repeat(50_000));
    let toml = tmp("long.toml");
    std::fs::write(&toml, format!("title = \"{}", "a".repeat(100_000))).unwrap();
    let grid = "bf=0:1:10000000,br=0:1:10000000,kf=1:2:10000000";
    let cases: [(Vec<&str>, &str); 4] = [
        (
            vec!["topology", &deep],
            "nested deeper than 128 levels at position 128",
        ),
        (
            vec!["topology", &long],
            "unexpected character '+' at position 1",
        ),
        (
            vec!["simulate", "--config", toml.to_str().unwrap()],
            "line 1, column 100010",
        ),
        (
            vec!["scan", "--grid", grid, "--out", "/nonexistent/x"],
            "about 9.000e21 points",
        ),
    ];
    for (args, needle) in &cases {
        let (code, _, err) = isdlab(args);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(needle), "{needle}: {err}");
        assert!(err.len() < 400, "{} bytes: {err}", err.len());
    }
    // A value that is not UTF-8 is named by its flag.
    for (flag, value) in [
        ("--topology", &b"L4\xff"[..]),
        ("--grid", &b"bf\xff=0:1:2"[..]),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_isdlab"))
            .args(["scan", "--inertance", "0:1:2", "--out", "/nonexistent/x"])
            .arg(flag)
            .arg(std::ffi::OsStr::from_bytes(value))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(
            err.contains(&format!("{flag}: the value")) && err.contains("not valid UTF-8"),
            "{err}"
        );
    }
    let _ = std::fs::remove_file(&toml);
}

/// Makes a FIFO at `p`.
/// A resume with other settings names each flag that differs and both
/// values, not a dump of the settings.
#[test]
fn a_resume_with_other_settings_names_the_flags() {
    let dir = tmp("resume-flags");
    let _ = std::fs::remove_dir_all(&dir);
    let (code, _, err) = zdt1(&dir, "8", "2", &[]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = zdt1(&dir, "12", "4", &["--resume", "--seed", "4"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--pop: checkpoint 8, this run 12; --seed: checkpoint 1, this run 4"),
        "{err}"
    );
    assert!(!err.contains("Settings {"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A `--points` row whose values raise a network above the supported order
/// is refused before the first batch, naming the row and its values; no
/// row is computed and no partial file or checkpoint is left.
#[test]
fn a_points_row_beyond_the_supported_order_is_refused_before_anything_runs() {
    let root = tmp("points-order");
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let points = root.join("points.csv");
    // Rows 1 and 2 leave b3 and b4 out (0: the branches open, 4 states);
    // row 3 sets both, distinct: 8 states, above the engine's 6.
    std::fs::write(
        &points,
        "b3f,b3r,b4f,b4r\n0,0,0,0\n0,0,0,0\n100,100,150,150\n",
    )
    .unwrap();
    let out = root.join("scan");
    let (code, _, err) = isdlab(&[
        "scan",
        "--points",
        points.to_str().unwrap(),
        "--topology",
        "K | b1 - k1 | b2 - k2 | b3 - k3 | b4 - k4",
        "--params",
        "b1f=200,b1r=200,b2f=300,b2r=300",
        "--duration",
        "0.2",
        "--batch",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("row 3 (b3f=100,b3r=100,b4f=150,b4r=150)")
            && err.contains("network order 8")
            && err.contains("nothing was computed"),
        "{err}"
    );
    let left: Vec<_> = std::fs::read_dir(&out)
        .map(|d| d.map(|e| e.unwrap().file_name()).collect())
        .unwrap_or_default();
    assert!(left.is_empty(), "debris: {left:?}");
    let _ = std::fs::remove_dir_all(&root);
}
