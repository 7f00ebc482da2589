//! Sets of result files, put in place all or nothing, with a journal that
//! the next isdlab finishes after a crash and a rollback when a commit
//! fails part-way.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use super::manifest::{self, Manifest};
use super::{not_a_regular_file, read_text, sync_dir, write_atomic, DirLock, LOCK, MANIFEST};

/// A set of files written together into one directory, all or nothing.
///
/// Each file goes to a temporary sibling first (fsynced); a failure while
/// writing (a full disk) leaves the directory as it was, the temporaries
/// removed, and names the file and the OS error. `FileSet::commit` then
/// refuses anything but a regular file where a file of the set goes, keeps
/// a hard link to every file it replaces or removes, writes the set's
/// journal ([`JOURNAL`]) and only then renames and removes. A failure at
/// any step rolls the directory back to the earlier set, whole; a crash
/// part-way through leaves the journal, and the next isdlab that opens the
/// directory ([`settle`], which `FileSet::new`, [`DirLock`] and the
/// readers of records call) finishes it, or rolls it back where it cannot.
/// No isdlab ever reads a mixed old and new set.
pub(crate) struct FileSet {
    dir: PathBuf,
    staged: Vec<Staged>,
    /// Files the commit removes (an earlier run's that this set does not
    /// replace); a name the set also writes is kept.
    removed: BTreeSet<String>,
}

/// A file of a set: where its bytes are, the name they take and their
/// SHA-256.
struct Staged {
    from: PathBuf,
    name: String,
    /// Written by someone else (a scan's rows): kept when the set is
    /// dropped uncommitted.
    adopted: bool,
    sha256: String,
}

/// A failed write of a `FileSet`: the file and the OS error.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {source}")]
pub struct WriteError {
    pub path: String,
    #[source]
    pub source: std::io::Error,
}

impl WriteError {
    /// The same error with `note` added to its message (what became of
    /// the directory).
    fn noting(self, note: &str) -> WriteError {
        WriteError {
            path: self.path,
            source: std::io::Error::new(self.source.kind(), format!("{}; {note}", self.source)),
        }
    }
}

/// The journal of a commit: written (atomically) before its first rename,
/// removed after its last step.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Journal {
    /// (file, the name it takes), in order; names within the directory.
    renames: Vec<(String, String)>,
    /// Files removed once every rename is done.
    removals: Vec<String>,
    /// (file, its hard link or copy): every file the commit replaces or
    /// removes, as it was, for a rollback. None in a journal of an isdlab
    /// that did not keep them (it can only be rolled forward).
    #[serde(default)]
    backups: Option<Vec<(String, String)>>,
}

/// The journal file of an output directory: present only while a set is
/// being put in place (or after a crash that interrupted it).
pub const JOURNAL: &str = ".isdlab-commit";

/// What [`settle`] did with an interrupted commit.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Settled {
    /// Its renames and removals were finished: the new set is in place.
    RolledForward,
    /// It could not be finished (the reason); the earlier set is back,
    /// whole.
    RolledBack(String),
}

impl FileSet {
    /// A set for `dir`, which is created if missing (it must be a
    /// directory); an interrupted commit is finished ([`settle`]) and stale
    /// temporaries of killed runs are removed.
    pub(crate) fn new(dir: &Path) -> Result<FileSet, WriteError> {
        let err = |source| WriteError {
            path: dir.display().to_string(),
            source,
        };
        if dir.exists() && !dir.is_dir() {
            return Err(err(std::io::Error::other("exists and is not a directory")));
        }
        fs::create_dir_all(dir).map_err(err)?;
        settle(dir)?;
        super::remove_stale_temporaries(dir);
        Ok(FileSet {
            dir: dir.to_path_buf(),
            staged: Vec::new(),
            removed: BTreeSet::new(),
        })
    }

    fn temporary(&self, name: &str) -> PathBuf {
        let ext = if name.ends_with(".png") {
            ".tmp.png"
        } else {
            ".tmp"
        };
        self.dir
            .join(format!(".{name}.{}{ext}", std::process::id()))
    }

    fn fail(&self, name: &str, source: std::io::Error) -> WriteError {
        failed_at(&self.dir, name, source)
    }

    fn stage(&mut self, from: PathBuf, name: &str, adopted: bool) -> Result<(), WriteError> {
        let sha256 = manifest::sha256_of(&from).map_err(|e| {
            if !adopted {
                let _ = fs::remove_file(&from);
            }
            self.fail(name, e)
        })?;
        self.staged.push(Staged {
            from,
            name: name.to_string(),
            adopted,
            sha256,
        });
        Ok(())
    }

    /// Stages a file's bytes.
    pub(crate) fn bytes(&mut self, name: &str, bytes: &[u8]) -> Result<(), WriteError> {
        self.written(name, |f| f.write_all(bytes))
    }

    /// Stages a file that `write` writes into the file it is given.
    pub(crate) fn written(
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
        self.stage(tmp, name, false)
    }

    /// Stages a file that `draw` writes to the path it is given (a PNG).
    pub(crate) fn drawn(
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
        self.stage(tmp, name, false)
    }

    /// Stages a file already written (and synced) in the set's directory
    /// under another name, such as a scan's `scan.csv.partial`: the commit
    /// renames it to `name`; a set dropped uncommitted (or a commit rolled
    /// back) leaves it where it was.
    pub(crate) fn adopt(&mut self, name: &str, from: &Path) -> Result<(), WriteError> {
        let inside = from
            .parent()
            .and_then(|p| fs::canonicalize(p).ok())
            .zip(fs::canonicalize(&self.dir).ok())
            .is_some_and(|(a, b)| a == b);
        if !inside || not_a_regular_file(from).is_some() || !from.is_file() {
            return Err(self.fail(
                name,
                std::io::Error::other(format!(
                    "{} is not a file of this directory",
                    from.display()
                )),
            ));
        }
        self.stage(from.to_path_buf(), name, true)
    }

    /// Has the commit remove `name` (a file of an earlier run that this
    /// set does not replace), unless the set writes it.
    pub(crate) fn remove(&mut self, name: &str) {
        self.removed.insert(name.to_string());
    }

    /// Where the staged file `name` is until the commit.
    pub(crate) fn staged_path(&self, name: &str) -> Option<&Path> {
        self.staged
            .iter()
            .rev()
            .find(|s| s.name == name)
            .map(|s| s.from.as_path())
    }

    /// Puts the set in place: writes the new manifest (see [`MANIFEST`]:
    /// every file's name and SHA-256) and the journal, then renames every
    /// staged file, removes what an earlier run wrote here and this one
    /// did not (and what [`FileSet::remove`] named), fsyncs the directory
    /// and removes the journal. Anything but a regular file where a file
    /// of the set goes (a directory, a symbolic link, a FIFO) is refused
    /// before anything changes. A failure at any rename or removal (an
    /// immutable file) rolls the directory back to the earlier set, whole,
    /// and the error says so.
    pub(crate) fn commit(mut self) -> Result<(), WriteError> {
        let journal = self.write_journal()?;
        apply(&self.dir, &journal).map(drop)
    }

    /// Keeps the last staging of each name (an earlier one's temporary is
    /// removed).
    fn dedupe(&mut self) {
        let mut seen = BTreeSet::new();
        let mut kept = Vec::new();
        for s in std::mem::take(&mut self.staged).into_iter().rev() {
            if seen.insert(s.name.clone()) {
                kept.push(s);
            } else if !s.adopted {
                let _ = fs::remove_file(&s.from);
            }
        }
        kept.reverse();
        self.staged = kept;
    }

    /// Stages the manifest, checks what is in the way, keeps the files the
    /// commit replaces or removes and writes the journal: from its return
    /// the journal holds the set.
    fn write_journal(&mut self) -> Result<Journal, WriteError> {
        self.dedupe();
        let names: BTreeMap<String, String> = self
            .staged
            .iter()
            .map(|s| (s.name.clone(), s.sha256.clone()))
            .collect();
        let (keep, stale) = self.manifest_plan(&names);
        self.bytes(MANIFEST, keep.text().as_bytes())?;
        let file_name = |p: &Path| {
            p.file_name()
                .map(|n| n.to_string_lossy().to_string())
                .unwrap_or_default()
        };
        let renames: Vec<(String, String)> = self
            .staged
            .iter()
            .map(|s| (file_name(&s.from), s.name.clone()))
            .collect();
        for (_, name) in &renames {
            if let Some(kind) = not_a_regular_file(&self.dir.join(name)) {
                return Err(self.fail(name, in_the_way(kind)));
            }
        }
        // Only regular files are removed: anything else of that name is
        // not isdlab's.
        let removals: Vec<String> = stale
            .into_iter()
            .chain(self.removed.iter().cloned())
            .filter(|n| !names.contains_key(n) && plain_file_name(n))
            .filter(|n| is_regular(&self.dir.join(n)))
            .collect::<BTreeSet<_>>()
            .into_iter()
            .collect();
        let touched: Vec<&str> = renames
            .iter()
            .map(|(_, n)| n.as_str())
            .chain(removals.iter().map(String::as_str))
            .collect();
        let backups = back_up(&self.dir, &touched)?;
        let journal = Journal {
            renames,
            removals,
            backups: Some(backups),
        };
        let journal_text = serde_json::to_string(&journal).unwrap_or_default();
        if let Err(e) = write_atomic(&self.dir.join(JOURNAL), journal_text.as_bytes()) {
            remove_backups(&self.dir, &journal);
            return Err(self.fail(JOURNAL, e));
        }
        // From here on the journal holds the set: nothing is removed on drop.
        self.staged.clear();
        if let Ok(mut owned) = OWNED.lock() {
            owned.insert(owned_key(&self.dir));
        }
        Ok(journal)
    }

    /// The manifest after this set, and the files of an earlier run to
    /// remove. The first set this process commits into a directory
    /// replaces the manifest of an earlier run and removes the files it
    /// listed that this set does not write (a heat map of an earlier grid
    /// beside a new sweep); later sets of the same process add to it.
    fn manifest_plan(&self, names: &BTreeMap<String, String>) -> (Manifest, BTreeSet<String>) {
        let earlier = Manifest::read(&self.dir).unwrap_or_default();
        let first = OWNED
            .lock()
            .map(|owned| !owned.contains(&owned_key(&self.dir)))
            .unwrap_or(true);
        let new = Manifest::of(names);
        if first {
            let stale = earlier
                .names()
                .filter(|n| !names.contains_key(*n))
                .map(str::to_string)
                .collect();
            (new, stale)
        } else {
            (earlier.joined(new), BTreeSet::new())
        }
    }
}

/// The error of `name` in `dir`.
fn failed_at(dir: &Path, name: &str, source: std::io::Error) -> WriteError {
    WriteError {
        path: dir.join(name).display().to_string(),
        source,
    }
}

/// The error for something other than a regular file where a file of a
/// set goes.
fn in_the_way(kind: &str) -> std::io::Error {
    std::io::Error::new(
        std::io::ErrorKind::AlreadyExists,
        format!(
            "is {kind} where isdlab puts this result file; nothing was changed: remove it or choose another --out"
        ),
    )
}

/// The name of the backup of `name` kept through a commit: a temporary
/// of this process, so a killed run's is swept up.
fn backup_name(name: &str) -> String {
    format!(".{name}.old.{}.tmp", std::process::id())
}

/// Keeps each of `names` that is a regular file in `dir`, as it is, under
/// [`backup_name`]: a hard link (a synced copy where the file system has
/// none). A failure removes those already kept and names the file.
fn back_up(dir: &Path, names: &[&str]) -> Result<Vec<(String, String)>, WriteError> {
    let mut kept: Vec<(String, String)> = Vec::new();
    for name in names {
        let path = dir.join(name);
        if !is_regular(&path) {
            continue;
        }
        let backup = backup_name(name);
        let to = dir.join(&backup);
        let _ = fs::remove_file(&to);
        let result = fs::hard_link(&path, &to).or_else(|_| {
            fs::copy(&path, &to)?;
            fs::File::open(&to)?.sync_all()
        });
        if let Err(e) = result {
            let _ = fs::remove_file(&to);
            for (_, b) in &kept {
                let _ = fs::remove_file(dir.join(b));
            }
            return Err(WriteError {
                path: path.display().to_string(),
                source: std::io::Error::new(
                    e.kind(),
                    format!(
                        "{e} (keeping the earlier file through the commit); nothing was changed"
                    ),
                ),
            });
        }
        kept.push(((*name).to_string(), backup));
    }
    Ok(kept)
}

fn remove_backups(dir: &Path, journal: &Journal) {
    for (_, b) in journal.backups.iter().flatten() {
        let _ = fs::remove_file(dir.join(b));
    }
}

/// Whether a name in the directory is a temporary of isdlab's.
fn is_temporary(name: &str) -> bool {
    name.starts_with('.') && (name.ends_with(".tmp") || name.ends_with(".tmp.png"))
}

fn exists(path: &Path) -> bool {
    fs::symlink_metadata(path).is_ok()
}

/// A regular file (a link is not followed).
fn is_regular(path: &Path) -> bool {
    fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_file())
}

/// Carries out a journal in `dir` (again, after a crash: a rename already
/// done is skipped), then removes it. Where a step fails, the journal's
/// backups put the earlier set back (see [`rollback`]).
fn apply(dir: &Path, journal: &Journal) -> Result<Settled, WriteError> {
    let fail = |name: &str, source| failed_at(dir, name, source);
    let backups = journal.backups.iter().flatten();
    let names = journal
        .renames
        .iter()
        .flat_map(|(a, b)| [a, b])
        .chain(&journal.removals)
        .chain(backups.flat_map(|(a, b)| [a, b]));
    if names.clone().any(|n| !plain_file_name(n)) {
        return Err(fail(
            JOURNAL,
            std::io::Error::other("names a file outside its directory"),
        ));
    }
    let forward = || -> Result<(), WriteError> {
        for (from, name) in &journal.renames {
            let (src, dst) = (dir.join(from), dir.join(name));
            if !exists(&src) && is_regular(&dst) {
                continue; // renamed before a crash
            }
            if let Some(kind) = not_a_regular_file(&dst) {
                return Err(fail(name, in_the_way(kind)));
            }
            fs::rename(&src, &dst).map_err(|e| fail(name, e))?;
        }
        for name in &journal.removals {
            match fs::remove_file(dir.join(name)) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(fail(name, e)),
            }
        }
        sync_dir(dir).map_err(|e| fail(".", e))
    };
    match forward() {
        Ok(()) => {
            remove_backups(dir, journal);
            finish(dir)?;
            Ok(Settled::RolledForward)
        }
        Err(e) => match rollback(dir, journal) {
            Ok(()) => Err(e.noting(&format!(
                "the commit was rolled back: {} holds its earlier set, whole",
                dir.display()
            ))),
            Err(r) => Err(e.noting(&format!(
                "it could not be rolled back either ({r}); {JOURNAL} is kept, and the next isdlab to open the directory tries again"
            ))),
        },
    }
}

/// Removes the journal of a commit carried out or undone.
fn finish(dir: &Path) -> Result<(), WriteError> {
    let fail = |name: &str, source| failed_at(dir, name, source);
    fs::remove_file(dir.join(JOURNAL)).map_err(|e| fail(JOURNAL, e))?;
    sync_dir(dir).map_err(|e| fail(".", e))
}

/// Undoes what of a journal was done: every file renamed into place goes
/// back to where it came from (a scan's rows to their partial file), every
/// file replaced or removed comes back from its backup, the set's
/// temporaries are removed and so is the journal.
fn rollback(dir: &Path, journal: &Journal) -> Result<(), String> {
    let Some(backups) = &journal.backups else {
        return Err("the journal keeps no copy of the earlier set".into());
    };
    for (from, name) in journal.renames.iter().rev() {
        let (src, dst) = (dir.join(from), dir.join(name));
        if !exists(&src) && is_regular(&dst) {
            fs::rename(&dst, &src).map_err(|e| format!("{}: {e}", dst.display()))?;
        }
    }
    // What is there now is the earlier file (never replaced, or not yet
    // removed); what is missing comes back.
    for (name, backup) in backups {
        let (dst, b) = (dir.join(name), dir.join(backup));
        if exists(&dst) {
            let _ = fs::remove_file(&b);
        } else {
            fs::rename(&b, &dst).map_err(|e| format!("{}: {e}", dst.display()))?;
        }
    }
    for (from, _) in &journal.renames {
        if is_temporary(from) {
            let _ = fs::remove_file(dir.join(from));
        }
    }
    sync_dir(dir).map_err(|e| e.to_string())?;
    finish(dir).map_err(|e| e.to_string())
}

/// Finishes a commit that a crash interrupted in `dir` (its [`JOURNAL`]),
/// so that the directory holds one set whole: the new one where the
/// journal's steps can be finished, else the earlier one. Returns what it
/// did (None: there was none). Call it with the directory's [`DirLock`]
/// held, or where no writer can run.
pub(crate) fn settle(dir: &Path) -> Result<Option<Settled>, WriteError> {
    let path = dir.join(JOURNAL);
    if !exists(&path) {
        return Ok(None);
    }
    let fail = |source: std::io::Error| WriteError {
        path: path.display().to_string(),
        source,
    };
    if let Some(kind) = not_a_regular_file(&path) {
        return Err(fail(std::io::Error::other(format!(
            "is {kind}, not isdlab's journal: remove it"
        ))));
    }
    let text = read_text(&path).map_err(fail)?;
    let journal: Journal = serde_json::from_str(&text).map_err(|e| {
        fail(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("an unreadable journal of an interrupted write ({e}); remove the directory's output and run again"),
        ))
    })?;
    match apply(dir, &journal) {
        Ok(s) => Ok(Some(s)),
        // Rolled back: the directory holds its earlier set and no journal.
        Err(e) if !exists(&path) => Ok(Some(Settled::RolledBack(e.to_string()))),
        Err(e) => Err(e),
    }
}

/// Makes `dir` fit to read: an interrupted commit found there is finished
/// under the directory's lock (see [`settle`]); returns what was done
/// (None: there was none). The error says why it could not be (another
/// isdlab is writing it; a directory that cannot be written).
pub(crate) fn settle_for_reading(dir: &Path) -> Result<Option<Settled>, String> {
    if !exists(&dir.join(JOURNAL)) {
        return Ok(None);
    }
    let lock = DirLock::acquire(dir).map_err(|e| {
        format!(
            "{}: holds a write that was interrupted ({JOURNAL}), which cannot be finished now: {e}",
            dir.display()
        )
    })?;
    Ok(lock.settled().cloned())
}

/// The directories this process has committed a set into.
static OWNED: std::sync::Mutex<BTreeSet<PathBuf>> = std::sync::Mutex::new(BTreeSet::new());

fn owned_key(dir: &Path) -> PathBuf {
    fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf())
}

/// A name of a file in the directory itself (no path, not `.` or `..`,
/// not the journal or the lock).
pub(super) fn plain_file_name(n: &str) -> bool {
    !n.is_empty() && n != "." && n != ".." && !n.contains(['/', '\\']) && n != JOURNAL && n != LOCK
}

impl Drop for FileSet {
    fn drop(&mut self) {
        for s in self.staged.iter().filter(|s| !s.adopted) {
            let _ = fs::remove_file(&s.from);
        }
    }
}

#[cfg(test)]
#[path = "set_tests.rs"]
mod tests;
