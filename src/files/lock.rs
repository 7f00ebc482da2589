//! One writer per output directory: the operating system's advisory lock.

use std::fs;
use std::io::Write;
use std::path::Path;

use super::manifest::{Manifest, MANIFEST};
use super::set::{settle, Settled, WriteError, JOURNAL};
use super::{not_a_regular_file, open_in_place, InPlaceError, LOCK};

/// An output directory held by this process: one writer at a time. The
/// lock is the operating system's advisory lock on `DIR/.isdlab-lock`
/// (which holds the holder's pid), so it ends with the process however
/// that ends: the lock of a killed holder is simply taken. The file is
/// removed when the holder lets go.
#[derive(Debug)]
pub struct DirLock {
    path: std::path::PathBuf,
    file: Option<fs::File>,
    settled: Option<Settled>,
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
    /// Something other than a regular file where isdlab puts a result
    /// file (a file of the earlier set, or one of the names in
    /// [`RESULT_NAMES`]): refused before anything is computed.
    #[error("{path} is {kind} where isdlab puts a result file: remove it or choose another --out (nothing was computed or written)")]
    InTheWay { path: String, kind: &'static str },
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
                settled: None,
            };
            // The pid only names the holder to a refused writer: a full
            // disk that cannot take it leaves the lock held, unnamed.
            let _ = lock.write_pid();
            lock.settled = settle(dir)?;
            check_in_the_way(dir)?;
            return Ok(lock);
        }
        Err(io(std::io::Error::other(
            "the lock file kept changing under this process",
        )))
    }

    /// What taking the directory did with a commit a crash had
    /// interrupted there (None: there was none).
    pub(crate) fn settled(&self) -> Option<&Settled> {
        self.settled.as_ref()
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

/// The fixed names of the files isdlab writes into an output directory
/// (a scan's per-metric plots among them; beyond them, the files an
/// earlier run listed in its manifest): a directory, a symbolic link or a FIFO at one
/// of them is refused when the directory is taken, before anything is
/// computed. The commit itself checks every name again.
pub const RESULT_NAMES: &[&str] = &[
    "av.png",
    "aw_pitch.png",
    "aw_roll.png",
    "aw_x.png",
    "aw_y.png",
    "aw_yaw.png",
    "aw_z.png",
    "aw_z_peak.png",
    "body_acc_rms.png",
    "checkpoint.json",
    "checkpoint.partial.json",
    "combined_pareto.csv",
    "combined_pareto.png",
    "confirmation.json",
    "crest_z.png",
    "dtl_rms.png",
    "dtl_rms_fl.png",
    "dtl_rms_fr.png",
    "dtl_rms_max.png",
    "dtl_rms_rl.png",
    "dtl_rms_rr.png",
    "final_speed.png",
    "fishhook.csv",
    "history.csv",
    "history.png",
    "hypervolume.png",
    "ltr_peak.png",
    "metrics.json",
    "mtvv_z.png",
    "networks.csv",
    "pareto.csv",
    "pareto.png",
    "passive.json",
    "pitch_acc_rms.png",
    "population.csv",
    "psd.csv",
    "psd.png",
    "psd_band.csv",
    "psd_mean.csv",
    "quarter_car.csv",
    "report.md",
    "roll_acc_peak.png",
    "roll_acc_rms.png",
    "roll_angle_peak.png",
    "run.json",
    "samples.csv",
    "samples.csv.partial",
    "scan.csv",
    "scan.csv.partial",
    "scan.json",
    "scan.progress.json",
    "search.json",
    "struts.csv",
    "sws_rms.png",
    "sws_rms_fl.png",
    "sws_rms_fr.png",
    "sws_rms_max.png",
    "sws_rms_rl.png",
    "sws_rms_rr.png",
    "table2.csv",
    "table4.csv",
    "timeseries.csv",
    "timeseries.png",
    "vdv_z.png",
    JOURNAL,
    MANIFEST,
];

/// Refuses anything but a regular file at a name isdlab writes in `dir`.
fn check_in_the_way(dir: &Path) -> Result<(), LockError> {
    let earlier = Manifest::read(dir).unwrap_or_default();
    let names = RESULT_NAMES
        .iter()
        .map(|n| n.to_string())
        .chain(earlier.names().map(str::to_string));
    for name in names {
        let path = dir.join(&name);
        if let Some(kind) = not_a_regular_file(&path) {
            return Err(LockError::InTheWay {
                path: path.display().to_string(),
                kind,
            });
        }
    }
    Ok(())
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
