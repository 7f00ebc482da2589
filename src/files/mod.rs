//! Atomic file output: every result file is written to a temporary sibling,
//! fsynced and renamed into place, so a crash or a full disk never leaves a
//! half-written result behind.

mod check;
mod lock;
mod manifest;
mod set;

pub use check::verify;
pub use lock::{DirLock, LockError, RESULT_NAMES};
pub use manifest::MANIFEST;
pub(crate) use set::{settle_for_reading, FileSet};
pub use set::{WriteError, JOURNAL};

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
pub(crate) fn remove_stale_temporaries(dir: &Path) -> usize {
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

/// Fsyncs a directory, so that renames into it survive a crash.
pub(crate) fn sync_dir(dir: &Path) -> std::io::Result<()> {
    fs::File::open(dir)?.sync_all()
}

/// The lock file of an output directory.
pub const LOCK: &str = ".isdlab-lock";

/// Why [`open_in_place`] refused a path.
#[derive(Debug)]
pub(crate) enum InPlaceError {
    /// Something other than a regular file is there ("a symbolic link", …).
    NotAFile(&'static str),
    /// The open itself failed.
    Io(std::io::Error),
}

/// Opens `path` with `options` for a file isdlab writes in place (a lock,
/// a partial file) without following a symbolic link or blocking on a
/// FIFO: anything but a regular file there, before or after the open (a
/// plant that raced the first check), is refused.
pub(crate) fn open_in_place(
    options: &mut fs::OpenOptions,
    path: &Path,
) -> Result<fs::File, InPlaceError> {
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
pub(crate) fn not_a_regular_file(path: &Path) -> Option<&'static str> {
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

/// Most bytes a text input of isdlab may hold (a config, a checkpoint, a
/// record): 64 MiB.
pub(crate) const MAX_TEXT_BYTES: u64 = 64 << 20;

/// Checks that `path` is a regular file (not a directory, a FIFO or a
/// device, which would block or never end) of at most `limit` bytes; the
/// error says which.
pub(crate) fn check_input_file(path: &Path, limit: u64) -> Result<(), std::io::Error> {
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
pub(crate) fn read_text(path: &Path) -> Result<String, std::io::Error> {
    check_input_file(path, MAX_TEXT_BYTES)?;
    let bytes = fs::read(path)?;
    String::from_utf8(bytes).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("is not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        )
    })
}
