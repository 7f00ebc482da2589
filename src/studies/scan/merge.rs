//! `isdlab merge` of a sharded scan: every shard of one scan once,
//! finished, into exactly the files of one unsharded run.

use super::*;

/// One shard's output directory, as merge reads it.
struct ShardDir {
    dir: PathBuf,
    record: ScanRecord,
    shard: Shard,
}

/// The shards of one scan, read and checked, before anything is written.
pub struct ShardSet {
    shards: Vec<ShardDir>,
}

impl ShardSet {
    /// Reads and checks the shards in `dirs`: shards of one scan (its
    /// fingerprint), each once, none missing, finished, and each shard's
    /// rows as its record counts and hashes them.
    pub fn read(dirs: &[PathBuf]) -> Result<ShardSet, ScanError> {
        read_shards(dirs).map(|shards| ShardSet { shards })
    }

    /// Stages the merged rows in `set` (scan.csv and samples.csv: exactly
    /// the files of one unsharded run) and returns their record: `shard`
    /// null, the range of the whole, the wall time the shards' sum. The
    /// report adds the rest of the set and commits it.
    pub fn write(&self, set: &mut FileSet) -> Result<ScanRecord, ScanError> {
        write_merged(&self.shards, set)
    }
}

fn read_shards(dirs: &[PathBuf]) -> Result<Vec<ShardDir>, ScanError> {
    if dirs.is_empty() {
        return Err(ScanError::Merge("no shard directories given".into()));
    }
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
fn check_shards(shards: &mut [ShardDir]) -> Result<(), ScanError> {
    let fp = |s: &ShardDir| s.record.fingerprint.clone();
    let first = fp(&shards[0]);
    for s in &shards[1..] {
        if fp(s) != first {
            return Err(ScanError::Merge(format!(
                "{} belongs to another scan (fingerprint {} ≠ {first} of {})",
                s.dir.display(),
                fp(s),
                shards[0].dir.display()
            )));
        }
    }
    let n = shards[0].shard.count;
    if let Some(s) = shards.iter().find(|s| s.shard.count != n) {
        return Err(ScanError::Merge(format!(
            "{} is shard {}/{} of a split into {} parts, {} is of a split into {n}",
            s.dir.display(),
            s.shard.index,
            s.shard.count,
            s.shard.count,
            shards[0].dir.display()
        )));
    }
    shards.sort_by_key(|s| s.shard.index);
    for w in shards.windows(2) {
        if w[0].shard.index == w[1].shard.index {
            return Err(ScanError::Merge(format!(
                "shard {}/{n} is given twice ({} and {})",
                w[0].shard.index,
                w[0].dir.display(),
                w[1].dir.display()
            )));
        }
    }
    let have: Vec<u64> = shards.iter().map(|s| s.shard.index).collect();
    let missing: Vec<String> = (1..=n)
        .filter(|i| !have.contains(i))
        .map(|i| format!("{i}/{n}"))
        .collect();
    if !missing.is_empty() {
        return Err(ScanError::Merge(format!(
            "missing shard(s) {}",
            missing.join(", ")
        )));
    }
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
