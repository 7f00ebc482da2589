//! `isdlab merge` of a sharded scan: every shard of one scan once,
//! finished, into exactly the files of one unsharded run.

use super::*;
use crate::studies::shards::{check_shard_set, ShardOf};

/// One shard's output directory, as merge reads it.
struct ShardDir {
    dir: PathBuf,
    record: ScanRecord,
    shard: Shard,
}

/// The shards of one scan, read and checked, before anything is written.
pub(crate) struct ShardSet {
    shards: Vec<ShardDir>,
}

impl ShardSet {
    /// Reads and checks the shards in `dirs`: shards of one scan (its
    /// fingerprint), each once, none missing, finished, and each shard's
    /// rows as its record counts and hashes them.
    pub(crate) fn read(dirs: &[PathBuf]) -> Result<ShardSet, ScanError> {
        read_shards(dirs).map(|shards| ShardSet { shards })
    }

    /// Stages the merged rows in `set` (scan.csv and samples.csv: exactly
    /// the files of one unsharded run) and returns their record: `shard`
    /// null, the range of the whole, the wall time the shards' sum. The
    /// report adds the rest of the set and commits it.
    pub(crate) fn write(&self, set: &mut FileSet) -> Result<ScanRecord, ScanError> {
        write_merged(&self.shards, set)
    }
}

fn read_shards(dirs: &[PathBuf]) -> Result<Vec<ShardDir>, ScanError> {
    let mut shards = Vec::new();
    for dir in dirs {
        crate::files::settle_for_reading(dir).map_err(ScanError::Merge)?;
        if !dir.join(SCAN_JSON).exists() {
            return Err(ScanError::Merge(format!(
                "{}: no such file (an unfinished or missing shard)",
                dir.join(SCAN_JSON).display()
            )));
        }
        if dir.join(PROGRESS).exists() {
            return Err(ScanError::Merge(format!(
                "{}: the shard is unfinished (it has {PROGRESS})",
                dir.display()
            )));
        }
        let record = ScanRecord::read(dir).map_err(ScanError::Merge)?;
        record.verify(dir).map_err(ScanError::Merge)?;
        let shard = record.shard.unwrap_or(Shard::WHOLE);
        shards.push(ShardDir {
            dir: dir.clone(),
            record,
            shard,
        });
    }
    check_shards(&mut shards)?;
    Ok(shards)
}

fn write_merged(shards: &[ShardDir], set: &mut FileSet) -> Result<ScanRecord, ScanError> {
    concatenate(shards, set, SCAN_CSV)?;
    if shards[0].record.samples_rows.is_some() {
        concatenate(shards, set, SAMPLES_CSV)?;
    } else {
        // A samples.csv of an earlier merge into the same directory.
        set.remove(SAMPLES_CSV);
    }
    let mut merged = shards[0].record.clone();
    merged.wall_time_s = shards.iter().map(|s| s.record.wall_time_s).sum();
    merged.shard = None;
    merged.range = [0, merged.points];
    merged.seal(set)?;
    Ok(merged)
}

/// One scan's shards, each once, none missing; sorts them by index.
fn check_shards(shards: &mut Vec<ShardDir>) -> Result<(), ScanError> {
    let order = {
        let of: Vec<ShardOf> = shards
            .iter()
            .map(|s| ShardOf {
                dir: &s.dir,
                shard: s.shard,
                identity: &s.record.fingerprint,
            })
            .collect();
        check_shard_set(&of, "scan").map_err(ScanError::Merge)?
    };
    let mut taken: Vec<Option<ShardDir>> = std::mem::take(shards).into_iter().map(Some).collect();
    *shards = order.iter().filter_map(|&k| taken[k].take()).collect();
    Ok(())
}

/// Stages the shards' `name` (their rows in shard order, the header once)
/// in `set`.
fn concatenate(shards: &[ShardDir], set: &mut FileSet, name: &str) -> Result<(), ScanError> {
    let named = |path: &Path| {
        let path = path.display().to_string();
        move |e: std::io::Error| std::io::Error::new(e.kind(), format!("reading {path}: {e}"))
    };
    set.written(name, |f| {
        let mut w = std::io::BufWriter::new(f);
        for (k, s) in shards.iter().enumerate() {
            let path = s.dir.join(name);
            let mut r = BufReader::new(File::open(&path).map_err(named(&path))?);
            let mut header = String::new();
            r.read_line(&mut header).map_err(named(&path))?;
            if k == 0 {
                w.write_all(header.as_bytes())?;
            }
            std::io::copy(&mut r, &mut w)?;
        }
        w.flush()
    })?;
    Ok(())
}
