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
    // An interrupted commit's files wait for [`settle`].
    if fs::symlink_metadata(dir.join(JOURNAL)).is_ok() {
        return 0;
    }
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

/// A set of files written together into one directory, all or nothing.
///
/// Each file goes to a temporary sibling first (fsynced); a failure while
/// writing (a full disk) leaves the directory as it was, the temporaries
/// removed, and names the file and the OS error. [`FileSet::commit`] then
/// writes the set's journal ([`JOURNAL`]: the renames and removals that
/// replace the old set by the new one) and only then renames and removes:
/// a crash part-way through leaves the journal, and the next isdlab that
/// opens the directory ([`settle`], which [`FileSet::new`], [`DirLock`] and
/// the readers of records call) finishes it. No isdlab ever reads a mixed
/// old and new set.
pub struct FileSet {
    dir: std::path::PathBuf,
    staged: Vec<Staged>,
    /// Files the commit removes (an earlier run's that this set does not
    /// replace); a name the set also writes is kept.
    removed: BTreeSet<String>,
}

/// A file of a set: where its bytes are and the name they take.
struct Staged {
    from: std::path::PathBuf,
    name: String,
    /// Written by someone else (a scan's rows): kept when the set is
    /// dropped uncommitted.
    adopted: bool,
}

/// A failed write of a [`FileSet`]: the file and the OS error.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {source}")]
pub struct WriteError {
    pub path: String,
    #[source]
    pub source: std::io::Error,
}

/// The journal of a commit: written (atomically) before its first rename,
/// removed after its last step.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Journal {
    /// (file, the name it takes), in order; names within the directory.
    renames: Vec<(String, String)>,
    /// Files removed once every rename is done.
    removals: Vec<String>,
}

/// The journal file of an output directory: present only while a set is
/// being put in place (or after a crash that interrupted it).
pub const JOURNAL: &str = ".isdlab-commit";

impl FileSet {
    /// A set for `dir`, which is created if missing (it must be a
    /// directory); an interrupted commit is finished ([`settle`]) and stale
    /// temporaries of killed runs are removed.
    pub fn new(dir: &Path) -> Result<FileSet, WriteError> {
        let err = |source| WriteError {
            path: dir.display().to_string(),
            source,
        };
        if dir.exists() && !dir.is_dir() {
            return Err(err(std::io::Error::other("exists and is not a directory")));
        }
        fs::create_dir_all(dir).map_err(err)?;
        settle(dir)?;
        remove_stale_temporaries(dir);
        Ok(FileSet {
            dir: dir.to_path_buf(),
            staged: Vec::new(),
            removed: BTreeSet::new(),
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

    fn stage(&mut self, from: std::path::PathBuf, name: &str, adopted: bool) {
        self.staged.push(Staged {
            from,
            name: name.to_string(),
            adopted,
        });
    }

    /// Stages a file's bytes.
    pub fn bytes(&mut self, name: &str, bytes: &[u8]) -> Result<(), WriteError> {
        self.written(name, |f| f.write_all(bytes))
    }

    /// Stages a file that `write` writes into the file it is given.
    pub fn written(
        &mut self,
        name: &str,
        write: impl FnOnce(&mut fs::File) -> std::io::Result<()>,
    ) -> Result<(), WriteError> {
        let tmp = self.temporary(name);
        let result = (|| -> std::io::Result<()> {
            let mut f = fs::File::create(&tmp)?;
            write(&mut f)?;
            f.sync_all()
        })();
        if let Err(e) = result {
            let _ = fs::remove_file(&tmp);
            return Err(self.fail(name, e));
        }
        self.stage(tmp, name, false);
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
        self.stage(tmp, name, false);
        Ok(())
    }

    /// Stages a file already written (and synced) in the set's directory
    /// under another name, such as a scan's `scan.csv.partial`: the commit
    /// renames it to `name`; a set dropped uncommitted leaves it alone.
    pub fn adopt(&mut self, name: &str, from: &Path) -> Result<(), WriteError> {
        let inside = from
            .parent()
            .and_then(|p| fs::canonicalize(p).ok())
            .zip(fs::canonicalize(&self.dir).ok())
            .is_some_and(|(a, b)| a == b);
        if !inside || !from.is_file() {
            return Err(self.fail(
                name,
                std::io::Error::other(format!(
                    "{} is not a file of this directory",
                    from.display()
                )),
            ));
        }
        self.stage(from.to_path_buf(), name, true);
        Ok(())
    }

    /// Has the commit remove `name` (a file of an earlier run that this
    /// set does not replace), unless the set writes it.
    pub fn remove(&mut self, name: &str) {
        self.removed.insert(name.to_string());
    }

    /// Where the staged file `name` is until the commit.
    pub fn staged_path(&self, name: &str) -> Option<&Path> {
        self.staged
            .iter()
            .rev()
            .find(|s| s.name == name)
            .map(|s| s.from.as_path())
    }

    /// Puts the set in place: writes the new manifest (see [`MANIFEST`])
    /// and the journal, then renames every staged file, removes what an
    /// earlier run wrote here and this one did not (and what
    /// [`FileSet::remove`] named), fsyncs the directory and removes the
    /// journal. A failure before the journal is written changes nothing.
    pub fn commit(mut self) -> Result<(), WriteError> {
        let journal = self.write_journal()?;
        apply(&self.dir, &journal)
    }

    /// Stages the manifest and writes the journal of the commit: from its
    /// return the journal holds the set.
    fn write_journal(&mut self) -> Result<Journal, WriteError> {
        let names: BTreeSet<String> = self.staged.iter().map(|s| s.name.clone()).collect();
        let (keep, stale) = self.manifest_plan(&names);
        let text: String = keep.iter().map(|n| format!("{n}\n")).collect();
        self.bytes(MANIFEST, text.as_bytes())?;
        let file_name = |p: &Path| {
            p.file_name()
                .map(|n| n.to_string_lossy().to_string())
                .unwrap_or_default()
        };
        let journal = Journal {
            renames: self
                .staged
                .iter()
                .map(|s| (file_name(&s.from), s.name.clone()))
                .collect(),
            removals: stale
                .into_iter()
                .chain(self.removed.iter().cloned())
                .filter(|n| !names.contains(n))
                .collect::<BTreeSet<_>>()
                .into_iter()
                .collect(),
        };
        let journal_text = serde_json::to_string(&journal).unwrap_or_default();
        write_atomic(&self.dir.join(JOURNAL), journal_text.as_bytes())
            .map_err(|e| self.fail(JOURNAL, e))?;
        // From here on the journal holds the set: nothing is removed on drop.
        self.staged.clear();
        if let Ok(mut owned) = OWNED.lock() {
            owned.insert(owned_key(&self.dir));
        }
        Ok(journal)
    }

    /// The manifest's names after this set, and the files of an earlier
    /// run to remove. The first set this process commits into a directory
    /// replaces the manifest of an earlier run and removes the files it
    /// listed that this set does not write (a heat map of an earlier grid
    /// beside a new sweep); later sets of the same process add to it.
    fn manifest_plan(&self, names: &BTreeSet<String>) -> (BTreeSet<String>, BTreeSet<String>) {
        let earlier: BTreeSet<String> = read_text(&self.dir.join(MANIFEST))
            .unwrap_or_default()
            .lines()
            .filter(|n| plain_name(n))
            .map(str::to_string)
            .collect();
        let first = OWNED
            .lock()
            .map(|owned| !owned.contains(&owned_key(&self.dir)))
            .unwrap_or(true);
        if first {
            let stale = earlier.difference(names).cloned().collect();
            (names.clone(), stale)
        } else {
            (earlier.union(names).cloned().collect(), BTreeSet::new())
        }
    }
}

/// Carries out a journal in `dir` (again, after a crash: a rename already
/// done is skipped), then removes it.
fn apply(dir: &Path, journal: &Journal) -> Result<(), WriteError> {
    let fail = |name: &str, source: std::io::Error| WriteError {
        path: dir.join(name).display().to_string(),
        source,
    };
    for (from, name) in &journal.renames {
        if !plain_file_name(from) || !plain_file_name(name) {
            return Err(fail(
                JOURNAL,
                std::io::Error::other("names a file outside its directory"),
            ));
        }
        match fs::rename(dir.join(from), dir.join(name)) {
            Ok(()) => {}
            // Renamed before the crash.
            Err(e) if e.kind() == std::io::ErrorKind::NotFound && dir.join(name).exists() => {}
            Err(e) => return Err(fail(name, e)),
        }
    }
    for name in journal.removals.iter().filter(|n| plain_file_name(n)) {
        match fs::remove_file(dir.join(name)) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(fail(name, e)),
        }
    }
    sync_dir(dir).map_err(|e| fail(".", e))?;
    fs::remove_file(dir.join(JOURNAL)).map_err(|e| fail(JOURNAL, e))?;
    sync_dir(dir).map_err(|e| fail(".", e))
}

/// Finishes a commit that a crash interrupted in `dir` (its [`JOURNAL`]),
/// so that the directory holds the new set whole. Returns whether there
/// was one. Call it with the directory's [`DirLock`] held, or where no
/// writer can run.
pub fn settle(dir: &Path) -> Result<bool, WriteError> {
    let path = dir.join(JOURNAL);
    if fs::symlink_metadata(&path).is_err() {
        return Ok(false);
    }
    let fail = |source: std::io::Error| WriteError {
        path: path.display().to_string(),
        source,
    };
    let text = read_text(&path).map_err(fail)?;
    let journal: Journal = serde_json::from_str(&text).map_err(|e| {
        fail(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("an unreadable journal of an interrupted write ({e}); remove the directory's output and run again"),
        ))
    })?;
    apply(dir, &journal)?;
    Ok(true)
}

/// Makes `dir` fit to read: an interrupted commit found there is finished
/// under the directory's lock (see [`settle`]). The error says why it
/// could not be (another isdlab is writing it; a directory that cannot be
/// written).
pub fn settle_for_reading(dir: &Path) -> Result<(), String> {
    if fs::symlink_metadata(dir.join(JOURNAL)).is_err() {
        return Ok(());
    }
    DirLock::acquire(dir).map(drop).map_err(|e| {
        format!(
            "{}: holds a write that was interrupted ({JOURNAL}), which cannot be finished now: {e}",
            dir.display()
        )
    })
}

/// The file in an output directory that names the files its last run
/// wrote through [`FileSet`]s, one per line: what the next run into the
/// directory removes where it writes other files. Files written otherwise
/// (checkpoints in progress, a scan's streamed rows) and a user's own
/// files are never listed, so never removed.
pub const MANIFEST: &str = ".isdlab-files";

/// The directories this process has committed a set into.
static OWNED: std::sync::Mutex<BTreeSet<std::path::PathBuf>> =
    std::sync::Mutex::new(BTreeSet::new());

fn owned_key(dir: &Path) -> std::path::PathBuf {
    fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf())
}

/// A manifest line that names a file of the directory itself.
fn plain_name(n: &str) -> bool {
    plain_file_name(n) && !n.starts_with('.')
}

/// A name of a file in the directory itself (no path, not `.` or `..`,
/// not the journal or the lock).
fn plain_file_name(n: &str) -> bool {
    !n.is_empty() && n != "." && n != ".." && !n.contains(['/', '\\']) && n != JOURNAL && n != LOCK
}

impl Drop for FileSet {
    fn drop(&mut self) {
        for s in self.staged.iter().filter(|s| !s.adopted) {
            let _ = fs::remove_file(&s.from);
        }
    }
}

/// Fsyncs a directory, so that renames into it survive a crash.
pub fn sync_dir(dir: &Path) -> std::io::Result<()> {
    fs::File::open(dir)?.sync_all()
}

/// The lock file of an output directory.
pub const LOCK: &str = ".isdlab-lock";

/// Why [`open_in_place`] refused a path.
#[derive(Debug)]
pub enum InPlaceError {
    /// Something other than a regular file is there ("a symbolic link", …).
    NotAFile(&'static str),
    /// The open itself failed.
    Io(std::io::Error),
}

/// Opens `path` with `options` for a file isdlab writes in place (a lock,
/// a partial file) without following a symbolic link or blocking on a
/// FIFO: anything but a regular file there, before or after the open (a
/// plant that raced the first check), is refused.
pub fn open_in_place(options: &mut fs::OpenOptions, path: &Path) -> Result<fs::File, InPlaceError> {
    if let Some(kind) = not_a_regular_file(path) {
        return Err(InPlaceError::NotAFile(kind));
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        // A link planted after the check is refused (ELOOP), not followed;
        // a FIFO does not block the open.
        options.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK);
    }
    let file = options
        .open(path)
        .map_err(|e| match not_a_regular_file(path) {
            Some(kind) => InPlaceError::NotAFile(kind),
            None => InPlaceError::Io(e),
        })?;
    match not_a_regular_file(path) {
        Some(kind) => Err(InPlaceError::NotAFile(kind)),
        None => Ok(file),
    }
}

/// What is at `path` when it is not a regular file ("a directory", "a
/// symbolic link", …), without following a link; None for a regular file
/// or nothing.
pub fn not_a_regular_file(path: &Path) -> Option<&'static str> {
    let m = fs::symlink_metadata(path).ok()?;
    let t = m.file_type();
    if t.is_file() {
        return None;
    }
    Some(if t.is_symlink() {
        "a symbolic link"
    } else if t.is_dir() {
        "a directory"
    } else {
        #[cfg(unix)]
        {
            use std::os::unix::fs::FileTypeExt;
            if t.is_fifo() {
                return Some("a FIFO");
            }
            if t.is_socket() {
                return Some("a socket");
            }
            if t.is_block_device() || t.is_char_device() {
                return Some("a device");
            }
        }
        "not a regular file"
    })
}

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
    /// Something other than a regular file (a directory, a symbolic link,
    /// a FIFO) where the lock file goes: isdlab neither follows nor
    /// replaces it.
    #[error(
        "{path} is {kind}, not isdlab's lock file: remove it (isdlab writes nothing through it)"
    )]
    NotALock { path: String, kind: &'static str },
    /// The directory's interrupted commit could not be finished.
    #[error("{0} (finishing the write a crash interrupted)")]
    Unsettled(#[from] WriteError),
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
        let not_a_lock = |kind| LockError::NotALock {
            path: path.display().to_string(),
            kind,
        };
        for _ in 0..8 {
            let mut options = fs::OpenOptions::new();
            options.read(true).write(true).create(true).truncate(false);
            let mut file = open_in_place(&mut options, &path).map_err(|e| match e {
                InPlaceError::NotAFile(kind) => not_a_lock(kind),
                InPlaceError::Io(e) => io(e),
            })?;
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
            settle(dir)?;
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

    /// A directory's files by name (the lock apart).
    fn contents(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
        fs::read_dir(dir)
            .unwrap()
            .flatten()
            .map(|e| (e.file_name().to_string_lossy().to_string(), e.path()))
            .filter(|(n, _)| n != LOCK)
            .map(|(n, p)| (n, fs::read(p).unwrap()))
            .collect()
    }

    #[test]
    fn a_commit_cut_short_after_any_rename_is_finished_by_the_next_opening() {
        let root = std::env::temp_dir().join(format!("isdlab-journal-{}", std::process::id()));
        let _ = fs::remove_dir_all(&root);
        // Old set: a, b, stale (manifest), the user's own notes, an old
        // scan checkpoint. New set: a, b, c, the rows adopted from a
        // partial file, the checkpoint removed.
        let old = |dir: &Path| {
            let mut set = FileSet::new(dir).unwrap();
            for n in ["a.txt", "b.txt", "stale.png"] {
                set.bytes(n, format!("old {n}").as_bytes()).unwrap();
            }
            set.commit().unwrap();
            fs::write(dir.join("notes.md"), b"mine").unwrap();
            fs::write(dir.join("progress.json"), b"{}").unwrap();
            fs::write(dir.join("rows.partial"), b"new rows").unwrap();
            OWNED.lock().unwrap().remove(&owned_key(dir));
        };
        let new = |dir: &Path| -> FileSet {
            let mut set = FileSet::new(dir).unwrap();
            for n in ["a.txt", "b.txt", "c.txt"] {
                set.bytes(n, format!("new {n}").as_bytes()).unwrap();
            }
            set.adopt("rows.csv", &dir.join("rows.partial")).unwrap();
            set.remove("progress.json");
            set
        };
        // The whole commit, for reference.
        let whole = root.join("whole");
        old(&whole);
        new(&whole).commit().unwrap();
        let expected = contents(&whole);
        assert_eq!(expected["a.txt"], b"new a.txt");
        assert_eq!(expected["rows.csv"], b"new rows");
        assert_eq!(expected["notes.md"], b"mine");
        for gone in ["stale.png", "progress.json", "rows.partial", JOURNAL] {
            assert!(!expected.contains_key(gone), "{gone} left");
        }
        assert_eq!(
            String::from_utf8_lossy(&expected[MANIFEST]),
            "a.txt\nb.txt\nc.txt\nrows.csv\n"
        );
        let renames = 5; // a, b, c, rows, the manifest
        for cut in 0..=renames {
            let dir = root.join(format!("cut-{cut}"));
            old(&dir);
            let mut set = new(&dir);
            let journal = set.write_journal().unwrap();
            assert_eq!(journal.renames.len(), renames);
            drop(set); // nothing of the journal's is removed
            for (from, to) in &journal.renames[..cut] {
                fs::rename(dir.join(from), dir.join(to)).unwrap();
            }
            // A crash here: the journal says what is left to do. The
            // sweep of stale temporaries leaves them alone meanwhile.
            assert!(dir.join(JOURNAL).exists());
            assert_eq!(remove_stale_temporaries(&dir), 0);
            let lock = DirLock::acquire(&dir).unwrap();
            assert!(!dir.join(JOURNAL).exists(), "cut after {cut}");
            drop(lock);
            assert_eq!(contents(&dir), expected, "cut after {cut} renames");
            assert!(!settle(&dir).unwrap(), "nothing left to settle");
        }
        // A reader finishes it too.
        let dir = root.join("read");
        old(&dir);
        let mut set = new(&dir);
        set.write_journal().unwrap();
        drop(set);
        settle_for_reading(&dir).unwrap();
        assert_eq!(contents(&dir), expected);
        // A journal that cannot be read is an error naming it, not a guess.
        fs::write(dir.join(JOURNAL), b"{\"renames\": [").unwrap();
        let err = FileSet::new(&dir).err().expect("refused").to_string();
        assert!(err.contains(JOURNAL), "{err}");
        let _ = fs::remove_dir_all(&root);
    }
}
