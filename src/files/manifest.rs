//! The manifest of an output directory: the files its last run wrote as
//! sets, each with its SHA-256.

use std::collections::BTreeMap;
use std::fs;
use std::io::Read;
use std::path::Path;

use sha2::{Digest, Sha256};

use super::read_text;
use super::set::plain_file_name;

/// The file in an output directory that names the files its last run
/// wrote through `super::FileSet`s, one a line, each after its SHA-256
/// in the form `sha256sum` writes and reads (`cd DIR && sha256sum -c
/// .isdlab-files` verifies them; so does `isdlab check DIR`). It is what
/// the next run into the directory removes where it writes other files.
/// Files written otherwise (checkpoints in progress, a scan's streamed
/// rows) and a user's own files are never listed, so never removed.
pub const MANIFEST: &str = ".isdlab-files";

/// A directory's manifest: each file's name and the SHA-256 recorded for
/// it (None where an earlier isdlab listed the name alone).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct Manifest {
    entries: BTreeMap<String, Option<String>>,
}

impl Manifest {
    /// The manifest of `dir`; None where it has none (or an unreadable
    /// one).
    pub(crate) fn read(dir: &Path) -> Option<Manifest> {
        read_text(&dir.join(MANIFEST))
            .ok()
            .map(|t| Manifest::parse(&t))
    }

    /// Parses a manifest: `SHA256  NAME` lines (`SHA256 *NAME` too), or a
    /// bare `NAME`. A line that names no file of the directory itself is
    /// left out.
    pub(crate) fn parse(text: &str) -> Manifest {
        let entries = text
            .lines()
            .map(|line| {
                let hashed = line.get(..64).filter(|h| is_sha256(h)).and_then(|h| {
                    let rest = &line[64..];
                    rest.strip_prefix("  ")
                        .or_else(|| rest.strip_prefix(" *"))
                        .map(|name| (name.to_string(), Some(h.to_string())))
                });
                hashed.unwrap_or_else(|| (line.to_string(), None))
            })
            .filter(|(n, _)| plain_name(n))
            .collect();
        Manifest { entries }
    }

    /// The manifest of files by name and SHA-256.
    pub(crate) fn of(files: &BTreeMap<String, String>) -> Manifest {
        Manifest {
            entries: files
                .iter()
                .filter(|(n, _)| plain_name(n))
                .map(|(n, h)| (n.clone(), Some(h.clone())))
                .collect(),
        }
    }

    /// This manifest with `other`'s entries added (replacing its own of
    /// the same name).
    pub(crate) fn joined(mut self, other: Manifest) -> Manifest {
        self.entries.extend(other.entries);
        self
    }

    pub(crate) fn names(&self) -> impl Iterator<Item = &str> + '_ {
        self.entries.keys().map(String::as_str)
    }

    /// (name, recorded SHA-256), by name.
    pub(crate) fn entries(&self) -> impl Iterator<Item = (&str, Option<&str>)> + '_ {
        self.entries.iter().map(|(n, h)| (n.as_str(), h.as_deref()))
    }

    /// The file's text.
    pub(crate) fn text(&self) -> String {
        self.entries
            .iter()
            .map(|(n, h)| match h {
                Some(h) => format!("{h}  {n}\n"),
                None => format!("{n}\n"),
            })
            .collect()
    }
}

fn is_sha256(h: &str) -> bool {
    h.len() == 64 && h.bytes().all(|b| matches!(b, b'0'..=b'9' | b'a'..=b'f'))
}

/// A manifest line that names a file of the directory itself.
fn plain_name(n: &str) -> bool {
    plain_file_name(n) && !n.starts_with('.')
}

/// The SHA-256 of a file's bytes, 64 lower-case hex digits.
pub(crate) fn sha256_of(path: &Path) -> std::io::Result<String> {
    let mut f = fs::File::open(path)?;
    let mut hash = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            break;
        }
        hash.update(&buf[..n]);
    }
    Ok(hash.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_manifest_reads_sha256sum_lines_and_bare_names_and_writes_what_it_read() {
        let h = "a".repeat(64);
        let text = format!("{h}  metrics.json\n{h} *psd.png\nold.csv\n../x\n.hidden\n");
        let m = Manifest::parse(&text);
        let entries: Vec<_> = m.entries().collect();
        assert_eq!(
            entries,
            vec![
                ("metrics.json", Some(h.as_str())),
                ("old.csv", None),
                ("psd.png", Some(h.as_str())),
            ]
        );
        assert_eq!(Manifest::parse(&m.text()), m);
        // The test vector of FIPS 180-2: "abc".
        let dir = std::env::temp_dir().join(format!("isdlab-sha-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        fs::write(dir.join("abc"), b"abc").unwrap();
        assert_eq!(
            sha256_of(&dir.join("abc")).unwrap(),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        let _ = fs::remove_dir_all(&dir);
    }
}
