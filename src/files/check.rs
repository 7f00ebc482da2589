//! Verifying a result directory (`isdlab check DIR`): its interrupted
//! commit settled, then every file of its set present with the SHA-256
//! its manifest records.

use std::fs;
use std::path::{Path, PathBuf};

use super::manifest::{sha256_of, Manifest, MANIFEST};
use super::set::{settle_for_reading, Settled, JOURNAL};
use super::{not_a_regular_file, read_text};

/// What became of one file of the set.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FileStatus {
    /// Present with the recorded SHA-256.
    Ok,
    /// Not there.
    Missing,
    /// Present with other bytes.
    Changed,
    /// Something other than a regular file ("a directory", …).
    NotAFile(&'static str),
    /// Listed without a SHA-256 (by an earlier isdlab): present, but
    /// its bytes cannot be verified.
    Unrecorded,
    /// Present but unreadable (the OS error).
    Unreadable(String),
}

impl FileStatus {
    /// The word `isdlab check` prints and writes to JSON.
    pub(crate) fn word(&self) -> &'static str {
        match self {
            FileStatus::Ok => "ok",
            FileStatus::Missing => "missing",
            FileStatus::Changed => "changed",
            FileStatus::NotAFile(_) => "not-a-file",
            FileStatus::Unrecorded => "unrecorded",
            FileStatus::Unreadable(_) => "unreadable",
        }
    }
}

/// One file of the set, verified.
#[derive(Clone, Debug)]
pub struct FileCheck {
    pub name: String,
    pub status: FileStatus,
    /// The SHA-256 the manifest records.
    pub recorded: Option<String>,
    /// The SHA-256 of the file found.
    pub found: Option<String>,
    /// The size of the file found, bytes.
    pub bytes: Option<u64>,
}

/// A result directory, verified.
#[derive(Clone, Debug)]
pub struct Verification {
    pub dir: PathBuf,
    /// What was done with a commit a crash had interrupted.
    pub settled: Option<Settled>,
    pub files: Vec<FileCheck>,
    /// The files of a run in progress or interrupted (a scan's partial
    /// rows, an optimisation's checkpoint in progress): not part of the
    /// set, listed for the reader.
    pub in_progress: Vec<String>,
}

impl Verification {
    /// The lines of `isdlab check`: what settling did, a line per file,
    /// the partial files, and the count.
    pub fn text_lines(&self) -> Vec<String> {
        let mut lines = Vec::new();
        if let Some(s) = &self.settled {
            lines.push(format!("{}: {}", self.dir.display(), settled_text(s)));
        }
        let width = self.files.iter().map(|f| f.name.len()).max().unwrap_or(4);
        for f in &self.files {
            let detail = match &f.status {
                FileStatus::Ok => format!(
                    "sha256 {}, {} bytes",
                    f.found.as_deref().unwrap_or(""),
                    f.bytes.unwrap_or(0)
                ),
                FileStatus::Missing => "not there".into(),
                FileStatus::Changed => format!(
                    "sha256 {}, recorded {}",
                    f.found.as_deref().unwrap_or(""),
                    f.recorded.as_deref().unwrap_or("")
                ),
                FileStatus::NotAFile(kind) => format!("is {kind}"),
                FileStatus::Unrecorded => {
                    "listed without a SHA-256 by an earlier isdlab: run it again to record one"
                        .into()
                }
                FileStatus::Unreadable(e) => e.clone(),
            };
            lines.push(format!(
                "{:<10} {:<width$}  {detail}",
                f.status.word(),
                f.name
            ));
        }
        for p in &self.in_progress {
            lines.push(format!(
                "{:<10} {:<width$}  a run in progress or interrupted (not part of the set; --resume continues it)",
                "partial", p
            ));
        }
        lines.push(format!(
            "{}: {} of {} files verified{}",
            self.dir.display(),
            self.count(|s| *s == FileStatus::Ok),
            self.files.len(),
            if self.whole() {
                ": the set is whole"
            } else {
                ""
            }
        ));
        lines
    }

    /// What `isdlab check --json` prints.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "directory": self.dir.display().to_string(),
            "whole": self.whole(),
            "settled": self.settled.as_ref().map(|s| match s {
                Settled::RolledForward => "rolled-forward",
                Settled::RolledBack(_) => "rolled-back",
            }),
            "files": self.files.iter().map(|f| serde_json::json!({
                "name": f.name,
                "status": f.status.word(),
                "sha256": f.found,
                "recorded_sha256": f.recorded,
                "bytes": f.bytes,
            })).collect::<Vec<_>>(),
            "in_progress": self.in_progress,
        })
    }

    /// Why the set is not whole, in a line; None when it is.
    pub fn failure(&self) -> Option<String> {
        (!self.whole()).then(|| {
            format!(
                "{}: {} of {} files do not verify",
                self.dir.display(),
                self.count(|s| *s != FileStatus::Ok),
                self.files.len()
            )
        })
    }

    fn count(&self, pick: impl Fn(&FileStatus) -> bool) -> usize {
        self.files.iter().filter(|f| pick(&f.status)).count()
    }

    /// Every file of the set present with its recorded SHA-256.
    pub(crate) fn whole(&self) -> bool {
        self.files.iter().all(|f| f.status == FileStatus::Ok)
    }
}

/// Why a directory could not be verified at all.
#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    #[error("{0}: no such directory")]
    NotADirectory(String),
    #[error("{0}: not an isdlab result directory (there is no {MANIFEST}, the list of the files a run wrote)")]
    NoManifest(String),
    #[error("{0}")]
    Unsettled(String),
    #[error("{0}: changed three times while it was verified: another isdlab is writing it; check again when it ends")]
    Busy(String),
}

impl CheckError {
    /// A directory that is not one isdlab wrote: bad input, not a failed
    /// verification.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            CheckError::NotADirectory(_) | CheckError::NoManifest(_)
        )
    }
}

/// The names of a run's files in progress, which the set does not hold.
const IN_PROGRESS: &[&str] = &[
    "checkpoint.partial.json",
    "samples.csv.partial",
    "scan.csv.partial",
    "scan.progress.json",
];

/// Settles `dir` (an interrupted commit is finished under the directory's
/// lock, or rolled back where it cannot be) and verifies every file its
/// manifest lists. A commit that runs meanwhile is waited out: the
/// verification is repeated while the manifest changes under it.
pub fn verify(dir: &Path) -> Result<Verification, CheckError> {
    let shown = dir.display().to_string();
    if !dir.is_dir() {
        return Err(CheckError::NotADirectory(shown));
    }
    let mut settled = None;
    for _ in 0..3 {
        settled = settled.or(settle_for_reading(dir).map_err(CheckError::Unsettled)?);
        let Ok(before) = read_text(&dir.join(MANIFEST)) else {
            return Err(CheckError::NoManifest(shown));
        };
        let manifest = Manifest::parse(&before);
        let files = manifest
            .entries()
            .map(|(name, recorded)| check_file(dir, name, recorded))
            .collect();
        let after = read_text(&dir.join(MANIFEST)).ok();
        if after.as_deref() != Some(before.as_str())
            || fs::symlink_metadata(dir.join(JOURNAL)).is_ok()
        {
            continue;
        }
        let in_progress = IN_PROGRESS
            .iter()
            .filter(|n| fs::symlink_metadata(dir.join(n)).is_ok())
            .map(|n| n.to_string())
            .collect();
        return Ok(Verification {
            dir: dir.to_path_buf(),
            settled,
            files,
            in_progress,
        });
    }
    Err(CheckError::Busy(shown))
}

fn check_file(dir: &Path, name: &str, recorded: Option<&str>) -> FileCheck {
    let path = dir.join(name);
    let mut check = FileCheck {
        name: name.to_string(),
        status: FileStatus::Ok,
        recorded: recorded.map(str::to_string),
        found: None,
        bytes: None,
    };
    if fs::symlink_metadata(&path).is_err() {
        check.status = FileStatus::Missing;
        return check;
    }
    if let Some(kind) = not_a_regular_file(&path) {
        check.status = FileStatus::NotAFile(kind);
        return check;
    }
    check.bytes = fs::metadata(&path).ok().map(|m| m.len());
    match sha256_of(&path) {
        Err(e) => check.status = FileStatus::Unreadable(e.to_string()),
        Ok(found) => {
            check.status = match recorded {
                None => FileStatus::Unrecorded,
                Some(r) if r == found => FileStatus::Ok,
                Some(_) => FileStatus::Changed,
            };
            check.found = Some(found);
        }
    }
    check
}

/// What settling a directory did, as `isdlab check` says it.
fn settled_text(s: &Settled) -> String {
    match s {
        Settled::RolledForward => {
            "finished the write a crash had interrupted: the new set is in place".into()
        }
        Settled::RolledBack(why) => format!(
            "rolled back the write a crash had interrupted, which could not be finished ({why}): the earlier set is in place"
        ),
    }
}
