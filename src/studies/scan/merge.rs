//! `isdlab merge` of a sharded scan: every shard of one scan once,
//! finished, into exactly the files of one unsharded run.

use super::*;

/// One shard's output directory, as merge reads it.
struct ShardDir {
    dir: PathBuf,
    record: ScanRecord,
    shard: Shard,
}

/// Combines the outputs of shards 1 … N of one scan into `out`: exactly
/// the files a single run writes (scan.csv, samples.csv, scan.json with
/// `shard` null and the range of the whole), apart from the wall time,
/// which is the shards' sum. Refuses shards of different scans, a missing
/// or duplicated shard and an unfinished one.
pub fn merge_shards(dirs: &[PathBuf], out: &Path) -> Result<ScanRecord, ScanError> {
    ShardSet::read(dirs)?.write(out)
}

/// The shards of one scan, read and checked, before anything is written.
pub struct ShardSet {
    shards: Vec<ShardDir>,
}

impl ShardSet {
    /// Reads and checks the shards in `dirs` (see [`merge_shards`]).
    pub fn read(dirs: &[PathBuf]) -> Result<ShardSet, ScanError> {
        read_shards(dirs).map(|shards| ShardSet { shards })
    }

    /// Writes the merged files into `out`.
    pub fn write(&self, out: &Path) -> Result<ScanRecord, ScanError> {
        write_merged(&self.shards, out)
    }
}

fn read_shards(dirs: &[PathBuf]) -> Result<Vec<ShardDir>, ScanError> {
    if dirs.is_empty() {
        return Err(ScanError::Merge("no shard directories given".into()));
    }
    let mut shards = Vec::new();
    for dir in dirs {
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

fn write_merged(shards: &[ShardDir], out: &Path) -> Result<ScanRecord, ScanError> {
    std::fs::create_dir_all(out).map_err(io(out))?;
    let statistical = shards[0].dir.join(SAMPLES_CSV).exists();
    let mut names = vec![SCAN_CSV];
    if statistical {
        names.push(SAMPLES_CSV);
    } else {
        // A samples.csv of an earlier merge into the same directory.
        let _ = std::fs::remove_file(out.join(SAMPLES_CSV));
    }
    for name in names {
        concatenate(shards, out, name)?;
    }
    let mut merged = shards[0].record.clone();
    merged.wall_time_s = shards.iter().map(|s| s.record.wall_time_s).sum();
    merged.shard = None;
    merged.range = [0, merged.points];
    merged.seal(out)?;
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

/// Concatenates the shards' `name` (their rows in shard order, the header
/// once) into `out`, through a partial file renamed into place.
fn concatenate(shards: &[ShardDir], out: &Path, name: &str) -> Result<(), ScanError> {
    let result = concatenate_into(shards, out, name);
    if result.is_err() {
        // A failed merge leaves no partial file behind.
        let _ = std::fs::remove_file(partial(out, name));
    }
    result
}

fn concatenate_into(shards: &[ShardDir], out: &Path, name: &str) -> Result<(), ScanError> {
    let target = partial(out, name);
    let mut w = std::io::BufWriter::new(File::create(&target).map_err(io(&target))?);
    for (k, s) in shards.iter().enumerate() {
        let path = s.dir.join(name);
        let mut r = BufReader::new(File::open(&path).map_err(io(&path))?);
        let mut header = String::new();
        r.read_line(&mut header).map_err(io(&path))?;
        if k == 0 {
            w.write_all(header.as_bytes()).map_err(io(&target))?;
        }
        std::io::copy(&mut r, &mut w).map_err(io(&path))?;
    }
    let f = w.into_inner().map_err(|e| io(&target)(e.into_error()))?;
    f.sync_all().map_err(io(&target))?;
    drop(f);
    std::fs::rename(&target, out.join(name)).map_err(io(&out.join(name)))?;
    Ok(())
}
