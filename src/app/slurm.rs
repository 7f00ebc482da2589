//! `isdlab slurm-script`: a Slurm job-array batch script whose task I runs
//! shard I/N of a scan or a network search, resumes a requeued task from
//! its checkpoint, and says how to merge the shards.

use std::path::{Path, PathBuf};

/// What the tasks run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TaskCommand {
    /// `isdlab scan`.
    Scan,
    /// `isdlab optimize --networks …`, a network search.
    Search,
}

impl TaskCommand {
    /// `scan` or `optimize`, as `--command` names it.
    pub fn parse(text: &str) -> Result<TaskCommand, SlurmError> {
        match text {
            "scan" => Ok(TaskCommand::Scan),
            "optimize" => Ok(TaskCommand::Search),
            other => Err(SlurmError(format!(
                "--command {other} is not allowed: allowed scan, optimize (a network search)"
            ))),
        }
    }

    /// The isdlab command the tasks run.
    pub(crate) fn name(self) -> &'static str {
        match self {
            TaskCommand::Scan => "scan",
            TaskCommand::Search => "optimize",
        }
    }
}

/// A script to write: the job's settings and what every task runs.
#[derive(Clone, Debug)]
pub struct SlurmRequest {
    pub command: TaskCommand,
    /// The scan's or search's own arguments (without `--shard`, `--out`
    /// and `--resume`, which the script sets).
    pub task_args: Vec<String>,
    /// The number of array tasks, one shard each: 1 to 1 000 000.
    pub shards: u64,
    /// Where the shards go (`OUT/shard-I`) and the tasks' Slurm logs.
    pub out: PathBuf,
    /// The isdlab binary the tasks run.
    pub isdlab: PathBuf,
    pub job_name: String,
    pub partition: Option<String>,
    /// A Slurm time limit (`HH:MM:SS`, `D-HH`, …).
    pub time: Option<String>,
    pub cpus_per_task: Option<u32>,
    /// At most this many tasks at once (`--array=1-N%P`).
    pub max_parallel: Option<u64>,
    /// The backend every task runs (`auto` resolved once, beforehand).
    pub backend: String,
    /// Whether a cpu task may pass `--threads $SLURM_CPUS_PER_TASK` (a
    /// scan that does not set it).
    pub takes_threads: bool,
}

/// Checks where a script goes (`--write`): a file's name, not a
/// directory.
pub fn check_destination(to: Option<&Path>) -> Result<(), super::AppError> {
    match to.filter(|w| w.is_dir()) {
        Some(w) => Err(super::AppError::Input(format!(
            "--write {} is a directory; give the script's file name",
            w.display()
        ))),
        None => Ok(()),
    }
}

/// A request that cannot make a script: the flag, its value and what is
/// allowed.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct SlurmError(pub String);

fn refuse<T>(message: String) -> Result<T, SlurmError> {
    Err(SlurmError(message))
}

impl SlurmRequest {
    /// Checks every field as the script writes it: a newline in one would
    /// end its `#SBATCH` line and run the rest as a command.
    pub fn check(&self) -> Result<(), SlurmError> {
        if self.shards == 0 || self.shards > 1_000_000 {
            return refuse(format!(
                "--shards {} is out of range: allowed 1 to 1000000",
                self.shards
            ));
        }
        name("--job-name", &self.job_name, "")?;
        if let Some(p) = &self.partition {
            name("--partition", p, ",")?;
        }
        if let Some(t) = &self.time {
            plain("--time", t)?;
            if !slurm_time(t) {
                return refuse(format!(
                    "--time {} is not a Slurm time limit: allowed MINUTES, MINUTES:SECONDS, HOURS:MINUTES:SECONDS, DAYS-HOURS, DAYS-HOURS:MINUTES, DAYS-HOURS:MINUTES:SECONDS (minutes and seconds below 60, hours below 24 after days) or UNLIMITED",
                    crate::validate::excerpt(t, 80)
                ));
            }
        }
        if let Some(c) = self.cpus_per_task {
            if c == 0 || c > 4096 {
                return refuse(format!(
                    "--cpus-per-task {c} is out of range: allowed 1 to 4096"
                ));
            }
        }
        if let Some(p) = self.max_parallel {
            if p == 0 || p > self.shards {
                return refuse(format!(
                    "--max-parallel {p} is out of range: allowed 1 to {} (the number of shards)",
                    self.shards
                ));
            }
        }
        path("--out", &absolute(&self.out))?;
        // Quoted wherever the script writes it.
        plain("--isdlab", &self.isdlab.display().to_string())?;
        check_task_args(&self.task_args)
    }

    /// Makes the output directory (Slurm opens each task's log there
    /// before the task runs) and writes the script atomically to `to`;
    /// returns the script.
    pub fn write(&self, to: Option<&Path>) -> Result<String, super::AppError> {
        use super::AppError;
        check_destination(to)?;
        std::fs::create_dir_all(&self.out)
            .map_err(|e| AppError::Failed(format!("{}: {e}", self.out.display())))?;
        let script = self.script();
        if let Some(path) = to {
            crate::files::write_atomic(path, script.as_bytes())
                .map_err(|e| AppError::Failed(format!("{}: {e}", path.display())))?;
        }
        Ok(script)
    }

    /// The script.
    pub(crate) fn script(&self) -> String {
        let mut s = self.header();
        s.push_str(&self.task_lines());
        s
    }

    /// The script's `#SBATCH` lines and the comment that says how to merge.
    fn header(&self) -> String {
        let n = self.shards;
        let out = absolute(&self.out);
        let mut s = String::from("#!/bin/bash\n");
        s.push_str(&format!(
            "#SBATCH --job-name={}\n",
            shell_quote(&self.job_name)
        ));
        match self.max_parallel {
            Some(p) => s.push_str(&format!("#SBATCH --array=1-{n}%{p}\n")),
            None => s.push_str(&format!("#SBATCH --array=1-{n}\n")),
        }
        s.push_str(&format!(
            "#SBATCH --output={}/slurm-%A_%a.out\n",
            out.display()
        ));
        if let Some(p) = &self.partition {
            s.push_str(&format!("#SBATCH --partition={}\n", shell_quote(p)));
        }
        if let Some(t) = &self.time {
            s.push_str(&format!("#SBATCH --time={}\n", shell_quote(t)));
        }
        if let Some(c) = self.cpus_per_task {
            s.push_str(&format!("#SBATCH --cpus-per-task={c}\n"));
        }
        s.push_str(&format!(
            "#\n# isdlab {what} in {n} shards: task I runs shard I/{n} into {out}/shard-I.\n\
             # A requeued task resumes from its last checkpoint; one that had finished\n\
             # returns at once. Every task runs --backend {backend}. When every task is\n\
             # done, combine them (the result is what one unsharded run writes):\n\
             #   {exe} merge {out}/shard-* --out {out}/merged\n\
             # or submit the merge after the array: sbatch --dependency=afterok:JOBID --wrap \"...\"\n\
             set -euo pipefail\n",
            exe = shell_quote(&self.isdlab.display().to_string()),
            out = out.display(),
            backend = self.backend,
            what = match self.command {
                TaskCommand::Search => "optimize --networks",
                TaskCommand::Scan => "scan",
            },
        ));
        s
    }

    /// The task's lines: its output directory, whether it resumes, and the
    /// command.
    fn task_lines(&self) -> String {
        let n = self.shards;
        let mut s = format!(
            "OUT={}/shard-${{SLURM_ARRAY_TASK_ID}}\n",
            shell_quote(&absolute(&self.out).display().to_string())
        );
        // A checkpoint resumes; a finished shard, resumed, returns at once
        // without computing anything again (a task requeued after it
        // finished).
        let marker = match self.command {
            TaskCommand::Search => "[ -f \"$OUT/search.json\" ]",
            TaskCommand::Scan => "[ -f \"$OUT/scan.progress.json\" ] || [ -f \"$OUT/scan.json\" ]",
        };
        s.push_str(&format!(
            "RESUME=\"\"\nif {marker}; then RESUME=--resume; fi\n"
        ));
        let mut args: Vec<String> = without_backend(&self.task_args)
            .iter()
            .map(|a| shell_quote(a))
            .collect();
        args.extend(["--backend".to_string(), shell_quote(&self.backend)]);
        if self.takes_threads && self.backend == "cpu" {
            args.push("${SLURM_CPUS_PER_TASK:+--threads \"$SLURM_CPUS_PER_TASK\"}".into());
        }
        let quiet = if self.task_args.iter().any(|a| a == "--quiet") {
            ""
        } else {
            " --quiet"
        };
        s.push_str(&format!(
            "{} {} {}{quiet} --shard \"${{SLURM_ARRAY_TASK_ID}}/{n}\" --out \"$OUT\" $RESUME\n",
            shell_quote(&self.isdlab.display().to_string()),
            self.command.name(),
            args.join(" ")
        ));
        s
    }
}

/// The tasks' own arguments: printable, and without the flags the script
/// sets itself.
pub(crate) fn check_task_args(args: &[String]) -> Result<(), SlurmError> {
    for a in args {
        plain("the scan's arguments:", a)?;
    }
    for forbidden in ["--shard", "--out", "--resume"] {
        if args
            .iter()
            .any(|a| a == forbidden || a.starts_with(&format!("{forbidden}=")))
        {
            return refuse(format!(
                "{forbidden} is set by the script; leave it out of the scan's arguments"
            ));
        }
    }
    Ok(())
}

/// A value without control characters.
fn plain(flag: &str, value: &str) -> Result<(), SlurmError> {
    match value.chars().find(|c| c.is_control()) {
        Some(c) => refuse(format!(
            "{flag} '{}' holds a control character ({:?}); allowed printable characters only",
            crate::validate::excerpt(&value.escape_debug().to_string(), 80),
            c
        )),
        None => Ok(()),
    }
}

/// A Slurm name: 1 to 200 of letters, digits, `-_.+` and `extra`.
fn name(flag: &str, value: &str, extra: &str) -> Result<(), SlurmError> {
    plain(flag, value)?;
    let ok = |c: char| c.is_ascii_alphanumeric() || "-_.+".contains(c) || extra.contains(c);
    if value.is_empty() || value.len() > 200 || !value.chars().all(ok) {
        return refuse(format!(
            "{flag} '{}' is not allowed: allowed 1 to 200 of letters, digits and -_.+{extra}",
            crate::validate::excerpt(value, 80)
        ));
    }
    Ok(())
}

/// A path the script writes quoted where the shell reads it, but in
/// `#SBATCH --output` and comments as it is.
fn path(flag: &str, p: &Path) -> Result<(), SlurmError> {
    let Some(text) = p.to_str() else {
        return refuse(format!("{flag} {}: the path is not UTF-8", p.display()));
    };
    plain(flag, text)?;
    if let Some(c) = text
        .chars()
        .find(|c| c.is_whitespace() || "\"'\\$`".contains(*c))
    {
        return refuse(format!(
            "{flag} {text}: the character {c:?} cannot be written into a Slurm script's #SBATCH lines; choose a path without spaces, quotes, backslashes, $ or `"
        ));
    }
    Ok(())
}

/// Whether `t` is one of Slurm's time-limit forms.
pub(crate) fn slurm_time(t: &str) -> bool {
    if matches!(t, "UNLIMITED" | "INFINITE" | "unlimited" | "infinite") {
        return true;
    }
    let number = |s: &str| -> Option<u64> {
        (!s.is_empty() && s.len() <= 9 && s.bytes().all(|b| b.is_ascii_digit()))
            .then(|| s.parse().ok())
            .flatten()
    };
    let below = |s: &str, limit: u64| number(s).filter(|v| *v < limit);
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, t),
    };
    let parts: Vec<&str> = rest.split(':').collect();
    match (days, parts.as_slice()) {
        (None, [m]) => number(m).is_some(),
        (None, [m, s]) => number(m).is_some() && below(s, 60).is_some(),
        (None, [h, m, s]) => {
            number(h).is_some() && below(m, 60).is_some() && below(s, 60).is_some()
        }
        (Some(d), [h]) => number(d).is_some() && below(h, 24).is_some(),
        (Some(d), [h, m]) => {
            number(d).is_some() && below(h, 24).is_some() && below(m, 60).is_some()
        }
        (Some(d), [h, m, s]) => {
            number(d).is_some()
                && below(h, 24).is_some()
                && below(m, 60).is_some()
                && below(s, 60).is_some()
        }
        _ => false,
    }
}

/// The arguments without `--backend X` (or `--backend=X`).
fn without_backend(args: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    let mut skip = false;
    for a in args {
        if skip {
            skip = false;
        } else if a == "--backend" {
            skip = true;
        } else if !a.starts_with("--backend=") {
            out.push(a.clone());
        }
    }
    out
}

/// `p`, made absolute against the working directory.
pub fn absolute(p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir()
            .map(|d| d.join(p))
            .unwrap_or_else(|_| p.to_path_buf())
    }
}

/// A word for a POSIX shell, single-quoted where needed.
pub fn shell_quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./:=,+@%".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}
