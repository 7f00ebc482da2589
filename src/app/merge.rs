//! `isdlab merge`: the output directories of a sharded scan or network
//! search put back together into exactly the files of one unsharded run
//! (but the wall time, the shards' sum).

use std::path::{Path, PathBuf};

use super::AppError;
use crate::files::{DirLock, FileSet, WriteError};
use crate::studies::networks::{
    finish_record, is_search, read_confirmations, SearchOutcome, SearchShards,
};
use crate::studies::scan::{ScanRecord, ShardSet};

/// What a merge wrote.
#[allow(clippy::large_enum_variant)] // one value a merge, returned once
pub enum Merged {
    /// A scan's shards: the merged scan's record.
    Scan(ScanRecord),
    /// A network search's shards: the merged search.
    Search(SearchOutcome),
}

/// Merges the shards in `dirs` (a scan's or a search's, in any order) into
/// `out`, which must not be one of them. The shards are read and checked
/// before `out` is taken and anything is written.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Merged, AppError> {
    // The output is not one of the inputs (a merge into its first shard
    // would overwrite what it reads).
    if out.exists() {
        let canonical = std::fs::canonicalize(out).map_err(|source| WriteError {
            path: out.display().to_string(),
            source,
        })?;
        if let Some(d) = dirs
            .iter()
            .find(|d| std::fs::canonicalize(d).is_ok_and(|c| c == canonical))
        {
            return Err(AppError::Input(format!(
                "--out {} is one of the shards to merge ({}); merge into a directory of its own",
                out.display(),
                d.display()
            )));
        }
    }
    if dirs.first().is_some_and(|d| is_search(d)) {
        return merge_search(dirs, out).map(Merged::Search);
    }
    let shards = ShardSet::read(dirs)?;
    let _lock = DirLock::acquire(out)?;
    let mut set = FileSet::new(out)?;
    let merged = shards.write(&mut set)?;
    let record = crate::report::scan::write_report(out, set, merged)?;
    Ok(Merged::Scan(record))
}

/// A search's shards: every island's files copied byte for byte, then the
/// search's result set and record.
fn merge_search(dirs: &[PathBuf], out: &Path) -> Result<SearchOutcome, AppError> {
    let shards = SearchShards::read(dirs).map_err(AppError::Input)?;
    let _lock = DirLock::acquire(out)?;
    for (net, src) in shards.islands() {
        copy_island(&src, &crate::studies::networks::island_dir(out, &net.id))?;
    }
    let (networks, states) = shards.networks_and_states();
    let confirmations = read_confirmations(out, networks, states).map_err(AppError::Input)?;
    let outcome = shards.outcome(confirmations);
    crate::report::networks::write_search_results(out, &outcome, shards.context())?;
    finish_record(out, &outcome.record)?;
    Ok(outcome)
}

/// An island's files (the list of what its run wrote among them, its
/// temporaries left out), copied byte for byte from `src` to `dst`.
fn copy_island(src: &Path, dst: &Path) -> Result<(), AppError> {
    let fail = |path: &Path, source: std::io::Error| WriteError {
        path: path.display().to_string(),
        source,
    };
    std::fs::create_dir_all(dst).map_err(|e| fail(dst, e))?;
    let entries = std::fs::read_dir(src).map_err(|e| fail(src, e))?;
    let mut names: Vec<String> = entries
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| !n.starts_with('.') || n == crate::files::MANIFEST)
        .collect();
    names.sort();
    for name in names {
        let bytes = std::fs::read(src.join(&name)).map_err(|e| fail(&src.join(&name), e))?;
        crate::files::write_atomic(&dst.join(&name), &bytes)
            .map_err(|e| fail(&dst.join(&name), e))?;
    }
    Ok(())
}
