//! Atomic file output: every result file is written to a temporary sibling,
//! fsynced and renamed into place, so a crash or a full disk never leaves a
//! half-written result behind.

use std::collections::BTreeSet;
use std::fs;
use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically (temporary file + fsync + rename +
/// fsync of the directory).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let write = || -> std::io::Result<()> {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    };
    // Whatever fails (a full disk, most often), no temporary stays behind.
    write().inspect_err(|_| {
        let _ = fs::remove_file(&tmp);
    })?;
    sync_dir(dir)
}

/// Removes the temporary files that a killed isdlab left in `dir`
/// (`.NAME.PID.tmp` and `.NAME.PID.tmp.png` of a process that no longer
/// runs); a live process's temporaries are left alone. Returns how many
/// were removed.
pub fn remove_stale_temporaries(dir: &Path) -> usize {
    let Ok(entries) = fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let Some(stem) = name
            .strip_suffix(".tmp")
            .or_else(|| name.strip_suffix(".tmp.png"))
        else {
            continue;
        };
        if !stem.starts_with('.') {
            continue;
        }
        let Some(pid) = stem.rsplit('.').next().and_then(|p| p.parse::<u32>().ok()) else {
            continue;
        };
        let alive = pid == std::process::id() || Path::new(&format!("/proc/{pid}")).exists();
        if !alive && fs::remove_file(e.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// A set of files written together into one directory: each goes to a
/// temporary sibling first (fsynced), and only when every one is written
/// are they renamed into place, in the order staged, and the directory
/// fsynced. A failure while writing (a full disk) leaves the directory as it
/// was, the temporaries removed, and names the file and the OS error.
/// Callers stage the set's record (metrics.json, run.json, scan.json) last:
/// a record that is new means every file of the set is.
pub struct FileSet {
    dir: std::path::PathBuf,
    /// (temporary, final name)
    staged: Vec<(std::path::PathBuf, String)>,
}

/// A failed write of a [`FileSet`]: the file and the OS error.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {source}")]
pub struct WriteError {
    pub path: String,
    #[source]
    pub source: std::io::Error,
}

impl FileSet {
    /// A set for `dir`, which is created if missing (it must be a
    /// directory); stale temporaries of killed runs are removed.
    pub fn new(dir: &Path) -> Result<FileSet, WriteError> {
        let err = |source| WriteError {
            path: dir.display().to_string(),
            source,
        };
        if dir.exists() && !dir.is_dir() {
            return Err(err(std::io::Error::other("exists and is not a directory")));
        }
        fs::create_dir_all(dir).map_err(err)?;
        remove_stale_temporaries(dir);
        Ok(FileSet {
            dir: dir.to_path_buf(),
            staged: Vec::new(),
        })
    }

    fn temporary(&self, name: &str) -> std::path::PathBuf {
        let ext = if name.ends_with(".png") {
            ".tmp.png"
        } else {
            ".tmp"
        };
        self.dir
            .join(format!(".{name}.{}{ext}", std::process::id()))
    }

    fn fail(&self, name: &str, source: std::io::Error) -> WriteError {
        WriteError {
            path: self.dir.join(name).display().to_string(),
            source,
        }
    }

    /// Stages a file's bytes.
    pub fn bytes(&mut self, name: &str, bytes: &[u8]) -> Result<(), WriteError> {
        let tmp = self.temporary(name);
        let write = || -> std::io::Result<()> {
            let mut f = fs::File::create(&tmp)?;
            f.write_all(bytes)?;
            f.sync_all()
        };
        if let Err(e) = write() {
            let _ = fs::remove_file(&tmp);
            return Err(self.fail(name, e));
        }
        self.staged.push((tmp, name.to_string()));
        Ok(())
    }

    /// Stages a file that `draw` writes to the path it is given (a PNG).
    pub fn drawn(
        &mut self,
        name: &str,
        draw: impl FnOnce(&Path) -> Result<(), String>,
    ) -> Result<(), WriteError> {
        let tmp = self.temporary(name);
        let result = draw(&tmp)
            .map_err(std::io::Error::other)
            .and_then(|()| fs::File::open(&tmp)?.sync_all());
        if let Err(e) = result {
            let _ = fs::remove_file(&tmp);
            return Err(self.fail(name, e));
        }
        self.staged.push((tmp, name.to_string()));
        Ok(())
    }

    /// Renames every staged file into place, removes what an earlier run
    /// wrote here and this one did not (see [`MANIFEST`]) and fsyncs the
    /// directory.
    pub fn commit(mut self) -> Result<(), WriteError> {
        let staged = std::mem::take(&mut self.staged);
        for (k, (tmp, name)) in staged.iter().enumerate() {
            if let Err(e) = fs::rename(tmp, self.dir.join(name)) {
                for (t, _) in &staged[k..] {
                    let _ = fs::remove_file(t);
                }
                return Err(self.fail(name, e));
            }
        }
        let names: BTreeSet<String> = staged.into_iter().map(|(_, n)| n).collect();
        self.own(names)?;
        sync_dir(&self.dir).map_err(|e| self.fail(".", e))
    }

    /// Records the set's names in the directory's manifest. The first set
    /// this process commits into a directory replaces the manifest of an
    /// earlier run and removes the files it listed that this set did not
    /// write (a heat map of an earlier grid beside a new sweep); later sets
    /// of the same process add to it.
    fn own(&self, names: BTreeSet<String>) -> Result<(), WriteError> {
        let manifest = self.dir.join(MANIFEST);
        let earlier: BTreeSet<String> = fs::read_to_string(&manifest)
            .unwrap_or_default()
            .lines()
            .filter(|n| plain_name(n))
            .map(str::to_string)
            .collect();
        let key = fs::canonicalize(&self.dir).unwrap_or_else(|_| self.dir.clone());
        let first = OWNED
            .lock()
            .map(|mut owned| owned.insert(key))
            .unwrap_or(true);
        let keep: BTreeSet<String> = if first {
            for stale in earlier.difference(&names) {
                match fs::remove_file(self.dir.join(stale)) {
                    Ok(()) => {}
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                    Err(e) => return Err(self.fail(stale, e)),
                }
            }
            names
        } else {
            earlier.union(&names).cloned().collect()
        };
        let text: String = keep.iter().map(|n| format!("{n}\n")).collect();
        write_atomic(&manifest, text.as_bytes()).map_err(|e| self.fail(MANIFEST, e))
    }
}

/// The file in an output directory that names the files its last run
/// wrote through [`FileSet`]s, one per line: what the next run into the
/// directory removes where it writes other files. Files written otherwise
/// (checkpoints, a scan's streamed rows) and a user's own files are never
/// listed, so never removed.
pub const MANIFEST: &str = ".isdlab-files";

/// The directories this process has committed a set into.
static OWNED: std::sync::Mutex<BTreeSet<std::path::PathBuf>> =
    std::sync::Mutex::new(BTreeSet::new());

/// A manifest line that names a file of the directory itself.
fn plain_name(n: &str) -> bool {
    !n.is_empty() && !n.starts_with('.') && !n.contains(['/', '\\']) && n != MANIFEST
}

impl Drop for FileSet {
    fn drop(&mut self) {
        for (tmp, _) in &self.staged {
            let _ = fs::remove_file(tmp);
        }
    }
}

/// Fsyncs a directory, so that renames into it survive a crash.
pub fn sync_dir(dir: &Path) -> std::io::Result<()> {
    fs::File::open(dir)?.sync_all()
}

/// The lock file of an output directory.
pub const LOCK: &str = ".isdlab-lock";

/// An output directory held by this process: one writer at a time. The
/// lock is the operating system's advisory lock on `DIR/.isdlab-lock`
/// (which holds the holder's pid), so it ends with the process however
/// that ends: the lock of a killed holder is simply taken. The file is
/// removed when the holder lets go.
#[derive(Debug)]
pub struct DirLock {
    path: std::path::PathBuf,
    file: Option<fs::File>,
}

/// Why an output directory could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    #[error("{dir}: another isdlab process{holder} is writing this output directory; wait for it to finish or choose another --out")]
    Held { dir: String, holder: String },
    #[error("{dir}: {source}")]
    Io {
        dir: String,
        #[source]
        source: std::io::Error,
    },
}

impl DirLock {
    /// Takes `dir` (created if missing) for this process, or says who holds
    /// it.
    pub fn acquire(dir: &Path) -> Result<DirLock, LockError> {
        let io = |source| LockError::Io {
            dir: dir.display().to_string(),
            source,
        };
        fs::create_dir_all(dir).map_err(io)?;
        let path = dir.join(LOCK);
        // A holder that lets go removes the file: a lock taken on the file
        // it just removed is taken again on the new one.
        for _ in 0..8 {
            let mut file = fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(io)?;
            match file.try_lock() {
                Ok(()) => {}
                Err(fs::TryLockError::WouldBlock) => {
                    let mut text = String::new();
                    let _ = std::io::Read::read_to_string(&mut file, &mut text);
                    let holder = match text.trim().parse::<u32>() {
                        Ok(pid) => format!(" (pid {pid})"),
                        Err(_) => String::new(),
                    };
                    return Err(LockError::Held {
                        dir: dir.display().to_string(),
                        holder,
                    });
                }
                Err(fs::TryLockError::Error(e)) => return Err(io(e)),
            }
            if !same_file(&path, &file) {
                continue;
            }
            let mut lock = DirLock {
                path: path.clone(),
                file: Some(file),
            };
            // The pid only names the holder to a refused writer: a full
            // disk that cannot take it leaves the lock held, unnamed.
            let _ = lock.write_pid();
            return Ok(lock);
        }
        Err(io(std::io::Error::other(
            "the lock file kept changing under this process",
        )))
    }

    fn write_pid(&mut self) -> std::io::Result<()> {
        use std::io::Seek;
        let file = self.file.as_mut().expect("held");
        file.set_len(0)?;
        file.seek(std::io::SeekFrom::Start(0))?;
        write!(file, "{}", std::process::id())?;
        file.flush()
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        // Removed while still locked, then let go.
        let _ = fs::remove_file(&self.path);
        self.file.take();
    }
}

/// Whether `path` still names the open `file` (not a file put in its
/// place).
#[cfg(unix)]
fn same_file(path: &Path, file: &fs::File) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (fs::metadata(path), file.metadata()) {
        (Ok(a), Ok(b)) => a.ino() == b.ino() && a.dev() == b.dev(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(path: &Path, _file: &fs::File) -> bool {
    path.exists()
}

/// Most bytes a text input of isdlab may hold (a config, a checkpoint, a
/// record): 64 MiB.
pub const MAX_TEXT_BYTES: u64 = 64 << 20;

/// Checks that `path` is a regular file (not a directory, a FIFO or a
/// device, which would block or never end) of at most `limit` bytes; the
/// error says which.
pub fn check_input_file(path: &Path, limit: u64) -> Result<(), std::io::Error> {
    let meta = fs::metadata(path)?;
    if !meta.is_file() {
        let what = if meta.is_dir() {
            "a directory"
        } else {
            "not a regular file (a FIFO, a device or a socket)"
        };
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("is {what}; a regular file is needed"),
        ));
    }
    if meta.len() > limit {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("holds {} bytes: allowed at most {limit}", meta.len()),
        ));
    }
    Ok(())
}

/// Reads a text input: a regular file of at most [`MAX_TEXT_BYTES`], UTF-8.
pub fn read_text(path: &Path) -> Result<String, std::io::Error> {
    check_input_file(path, MAX_TEXT_BYTES)?;
    let bytes = fs::read(path)?;
    String::from_utf8(bytes).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("is not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stale_temporaries_of_dead_processes_are_removed_and_others_kept() {
        let dir = std::env::temp_dir().join(format!("isdlab-files-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        // PID 0 never names a user process; this process is alive.
        let dead = dir.join(".checkpoint.json.0.tmp");
        let dead_png = dir.join(".pareto.png.0.tmp.png");
        let live = dir.join(format!(".scan.csv.{}.tmp", std::process::id()));
        let keep = dir.join("scan.csv");
        for p in [&dead, &dead_png, &live, &keep] {
            fs::write(p, b"x").unwrap();
        }
        assert_eq!(remove_stale_temporaries(&dir), 2);
        assert!(!dead.exists() && !dead_png.exists());
        assert!(live.exists() && keep.exists());
        write_atomic(&dir.join("a.txt"), b"hello").unwrap();
        // A set that fails part-way changes nothing.
        let mut set = FileSet::new(&dir).unwrap();
        set.bytes("a.txt", b"new").unwrap();
        let err = set.drawn("b.png", |_| Err("no plot".into())).unwrap_err();
        assert!(
            err.to_string().contains("b.png") && err.to_string().contains("no plot"),
            "{err}"
        );
        drop(set);
        assert_eq!(fs::read(dir.join("a.txt")).unwrap(), b"hello");
        assert_eq!(
            fs::read_dir(&dir).unwrap().count(),
            3,
            "scan.csv, a.txt and the live temporary"
        );
        let mut set = FileSet::new(&dir).unwrap();
        set.bytes("a.txt", b"new").unwrap();
        set.bytes("c.txt", b"c").unwrap();
        set.commit().unwrap();
        assert_eq!(fs::read(dir.join("a.txt")).unwrap(), b"new");
        let not_dir = FileSet::new(&dir.join("a.txt"))
            .err()
            .expect("a file is not a directory");
        assert!(not_dir.to_string().contains("not a directory"), "{not_dir}");
        let _ = fs::remove_dir_all(&dir);
    }
}
