//! `isdlab check DIR`: settles a result directory and verifies every file
//! of its set against the SHA-256 its manifest records.

use isdlab::files::{verify, FileStatus, Settled, Verification};

use super::args::CheckArgs;
use super::failure::Failure;
use super::out::outln;

pub fn check(args: CheckArgs) -> Result<(), Failure> {
    let v = verify(&args.dir).map_err(|e| Failure {
        code: if e.is_bad_input() { 2 } else { 1 },
        message: e.to_string(),
    })?;
    if args.json {
        outln!("{}", json(&v))?;
    } else {
        print_text(&v)?;
    }
    if v.whole() {
        Ok(())
    } else {
        let bad = v
            .files
            .iter()
            .filter(|f| f.status != FileStatus::Ok)
            .count();
        Err(Failure {
            code: 1,
            message: format!(
                "{}: {bad} of {} files do not verify",
                args.dir.display(),
                v.files.len()
            ),
        })
    }
}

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

fn print_text(v: &Verification) -> Result<(), Failure> {
    if let Some(s) = &v.settled {
        outln!("{}: {}", v.dir.display(), settled_text(s))?;
    }
    let width = v.files.iter().map(|f| f.name.len()).max().unwrap_or(4);
    for f in &v.files {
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
                "listed without a SHA-256 by an earlier isdlab: run it again to record one".into()
            }
            FileStatus::Unreadable(e) => e.clone(),
        };
        outln!("{:<10} {:<width$}  {detail}", f.status.word(), f.name)?;
    }
    for p in &v.in_progress {
        outln!(
            "{:<10} {:<width$}  a run in progress or interrupted (not part of the set; --resume continues it)",
            "partial",
            p
        )?;
    }
    let ok = v
        .files
        .iter()
        .filter(|f| f.status == FileStatus::Ok)
        .count();
    outln!(
        "{}: {ok} of {} files verified{}",
        v.dir.display(),
        v.files.len(),
        if v.whole() { ": the set is whole" } else { "" }
    )
}

fn json(v: &Verification) -> serde_json::Value {
    serde_json::json!({
        "directory": v.dir.display().to_string(),
        "whole": v.whole(),
        "settled": v.settled.as_ref().map(|s| match s {
            Settled::RolledForward => "rolled-forward",
            Settled::RolledBack(_) => "rolled-back",
        }),
        "files": v.files.iter().map(|f| serde_json::json!({
            "name": f.name,
            "status": f.status.word(),
            "sha256": f.found,
            "recorded_sha256": f.recorded,
            "bytes": f.bytes,
        })).collect::<Vec<_>>(),
        "in_progress": v.in_progress,
    })
}
