//! The commit's tests: a set that fails while written, a commit cut short
//! by a crash after any rename, a commit that fails part-way.

use super::*;
use crate::files::remove_stale_temporaries;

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

/// The old set of the commit tests: a, b, stale (manifest), the user's own
/// notes, an old scan checkpoint, the new run's rows in their partial file.
fn old(dir: &Path) {
    let mut set = FileSet::new(dir).unwrap();
    for n in ["a.txt", "b.txt", "stale.png"] {
        set.bytes(n, format!("old {n}").as_bytes()).unwrap();
    }
    set.commit().unwrap();
    fs::write(dir.join("notes.md"), b"mine").unwrap();
    fs::write(dir.join("progress.json"), b"{}").unwrap();
    fs::write(dir.join("rows.partial"), b"new rows").unwrap();
    OWNED.lock().unwrap().remove(&owned_key(dir));
}

/// The new set: a, b, c, the rows adopted from the partial file, the
/// checkpoint removed.
fn new(dir: &Path) -> FileSet {
    let mut set = FileSet::new(dir).unwrap();
    for n in ["a.txt", "b.txt", "c.txt"] {
        set.bytes(n, format!("new {n}").as_bytes()).unwrap();
    }
    set.adopt("rows.csv", &dir.join("rows.partial")).unwrap();
    set.remove("progress.json");
    set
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
    let listed = Manifest::parse(&String::from_utf8_lossy(&expected[MANIFEST]));
    let names: Vec<_> = listed.names().collect();
    assert_eq!(names, ["a.txt", "b.txt", "c.txt", "rows.csv"]);
    for (name, sha) in listed.entries() {
        let want = super::manifest::sha256_of(&whole.join(name)).unwrap();
        assert_eq!(sha, Some(want.as_str()), "{name}");
    }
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
        assert_eq!(settle(&dir).unwrap(), None, "nothing left to settle");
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

#[test]
fn a_commit_that_fails_part_way_rolls_back_to_the_earlier_set_whole() {
    let root = std::env::temp_dir().join(format!("isdlab-rollback-{}", std::process::id()));
    let _ = fs::remove_dir_all(&root);
    // A directory where a file of the set goes: refused before any
    // rename, nothing changed.
    let dir = root.join("refused");
    old(&dir);
    let before = contents(&dir);
    fs::create_dir(dir.join("c.txt")).unwrap();
    let err = new(&dir).commit().unwrap_err().to_string();
    assert!(
        err.contains("c.txt") && err.contains("a directory"),
        "{err}"
    );
    fs::remove_dir(dir.join("c.txt")).unwrap();
    assert_eq!(contents(&dir), before, "nothing changed");
    OWNED.lock().unwrap().remove(&owned_key(&dir));
    new(&dir).commit().unwrap();
    assert_eq!(contents(&dir)["c.txt"], b"new c.txt");
    // One planted after the check, at the third of five renames: the
    // two done are undone, the rows go back to their partial file.
    let dir = root.join("rolled-back");
    old(&dir);
    let before = contents(&dir);
    let mut set = new(&dir);
    let journal = set.write_journal().unwrap();
    drop(set);
    assert_eq!(journal.renames[2].1, "c.txt");
    fs::create_dir(dir.join("c.txt")).unwrap();
    let err = apply(&dir, &journal).unwrap_err().to_string();
    assert!(
        err.contains("c.txt") && err.contains("rolled back"),
        "{err}"
    );
    fs::remove_dir(dir.join("c.txt")).unwrap();
    assert_eq!(contents(&dir), before, "the earlier set, whole");
    // The same after a crash: the next opening cannot finish it and
    // rolls it back; the directory is usable.
    let dir = root.join("crashed");
    old(&dir);
    let before = contents(&dir);
    let mut set = new(&dir);
    let journal = set.write_journal().unwrap();
    drop(set);
    for (from, to) in &journal.renames[..2] {
        fs::rename(dir.join(from), dir.join(to)).unwrap();
    }
    fs::create_dir(dir.join("c.txt")).unwrap();
    let lock = DirLock::acquire(&dir).unwrap();
    assert!(
        matches!(lock.settled(), Some(Settled::RolledBack(why)) if why.contains("c.txt")),
        "{:?}",
        lock.settled()
    );
    drop(lock);
    fs::remove_dir(dir.join("c.txt")).unwrap();
    assert_eq!(contents(&dir), before, "the earlier set, whole");
    let _ = fs::remove_dir_all(&root);
}
