//! The library's layers, read from its source: every `crate::` path a
//! module uses (outside comments and test modules) must point to its own
//! layer or one below, and no two modules may import each other, directly
//! or through others.
//!
//! Layers, bottom up: foundations (validate, dsp, files, hash, json) →
//! model → config → engine → opt → studies → report → app (the commands'
//! work as library functions) → the binary (`main`
//! and `cli`), which uses the library only through `isdlab::` and whose
//! own modules import each other (`super::`) without a circle either.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const LAYERS: [(&str, &[&str]); 9] = [
    ("foundations", &["validate", "dsp", "files", "hash", "json"]),
    ("model", &["model"]),
    ("config", &["config"]),
    ("engine", &["engine"]),
    ("opt", &["opt"]),
    ("studies", &["studies"]),
    ("report", &["report"]),
    ("app", &["app"]),
    ("binary", &["main", "cli"]),
];

fn layer_of(module: &str) -> Option<usize> {
    let top = module.split("::").next()?;
    LAYERS.iter().position(|(_, mods)| mods.contains(&top))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let p = e.expect("directory entry").path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The crate's modules, the library's and the binary's (path → source
/// without comments and test modules).
fn library_modules() -> BTreeMap<String, String> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    // src/tests holds the unit tests of the library's internals: test
    // modules, like a module's own `#[cfg(test)]` part.
    files.retain(|f| !f.starts_with(src.join("tests")));
    let mut out = BTreeMap::new();
    for f in files {
        let rel = f.strip_prefix(&src).expect("under src").with_extension("");
        let mut m = rel.to_string_lossy().replace('/', "::");
        if let Some(stripped) = m.strip_suffix("::mod") {
            m = stripped.to_string();
        }
        let text = std::fs::read_to_string(&f).expect("readable source");
        let code = text.split("#[cfg(test)]").next().unwrap_or("");
        let code: String = code
            .lines()
            .filter(|l| !l.trim_start().starts_with("//"))
            .collect::<Vec<_>>()
            .join("\n");
        out.insert(m, code);
    }
    out
}

/// The modules a source refers to: by `crate::` paths (resolved to the
/// longest known module prefix); in the binary also by `super::` (from a
/// `cli` module), `cli::` (from main) and `isdlab::` (the library).
fn imports(module: &str, code: &str, known: &BTreeSet<String>) -> BTreeSet<String> {
    let binary = module == "main" || module.starts_with("cli::");
    let mut prefixes: Vec<(&str, &str)> = vec![("crate::", "")];
    if binary {
        prefixes = vec![("crate::", ""), ("isdlab::", ""), ("super::", "cli::")];
        if module == "main" {
            prefixes.push(("cli::", "cli::"));
        }
    }
    let mut out = BTreeSet::new();
    for (prefix, root) in prefixes {
        for (i, _) in code.match_indices(prefix) {
            // A whole path segment: `isdlab::` inside `crate::isdlab::`
            // or `xsuper::` is not one.
            let before = code[..i].chars().next_back();
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
                continue;
            }
            let path: String = code[i + prefix.len()..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                .collect();
            let path = format!("{root}{path}");
            let parts: Vec<&str> = path.split("::").filter(|p| !p.is_empty()).collect();
            for k in (1..=parts.len()).rev() {
                let candidate = parts[..k].join("::");
                if known.contains(&candidate) {
                    if candidate != module && !module.starts_with(&format!("{candidate}::")) {
                        out.insert(candidate);
                    }
                    break;
                }
            }
        }
    }
    out
}

#[test]
fn every_import_points_to_its_own_layer_or_below() {
    let modules = library_modules();
    let known: BTreeSet<String> = modules.keys().cloned().collect();
    let mut upward = Vec::new();
    for (m, code) in &modules {
        let Some(from) = layer_of(m) else {
            continue;
        };
        for target in imports(m, code, &known) {
            if let Some(to) = layer_of(&target) {
                if to > from {
                    upward.push(format!(
                        "{m} ({}) imports {target} ({})",
                        LAYERS[from].0, LAYERS[to].0
                    ));
                }
            }
        }
    }
    assert!(upward.is_empty(), "upward imports:\n{}", upward.join("\n"));
}

#[test]
fn every_library_module_belongs_to_a_layer() {
    let unplaced: Vec<String> = library_modules()
        .keys()
        .filter(|m| *m != "lib" && layer_of(m).is_none())
        .cloned()
        .collect();
    assert!(unplaced.is_empty(), "modules in no layer: {unplaced:?}");
}

#[test]
fn no_two_modules_import_each_other_directly_or_through_others() {
    let modules = library_modules();
    let known: BTreeSet<String> = modules.keys().cloned().collect();
    let edges: BTreeMap<String, BTreeSet<String>> = modules
        .iter()
        .filter(|(m, _)| *m != "lib")
        .map(|(m, code)| (m.clone(), imports(m, code, &known)))
        .collect();
    // A module reaches itself through its imports: a circle.
    let mut circles = Vec::new();
    for start in edges.keys() {
        let mut stack: Vec<(String, Vec<String>)> = vec![(start.clone(), vec![start.clone()])];
        let mut seen = BTreeSet::new();
        while let Some((m, path)) = stack.pop() {
            for next in edges.get(&m).into_iter().flatten() {
                if next == start {
                    circles.push(format!("{} → {start}", path.join(" → ")));
                } else if seen.insert(next.clone()) {
                    let mut p = path.clone();
                    p.push(next.clone());
                    stack.push((next.clone(), p));
                }
            }
        }
    }
    assert!(
        circles.is_empty(),
        "import circles:\n{}",
        circles.join("\n")
    );
}

#[test]
fn the_binary_is_read_too() {
    // The reading above must see the binary's modules and their imports,
    // or its circles would pass unseen.
    let modules = library_modules();
    let known: BTreeSet<String> = modules.keys().cloned().collect();
    for m in [
        "main",
        "cli::args",
        "cli::commands",
        "cli::scan",
        "cli::failure",
    ] {
        assert!(known.contains(m), "{m} not read: {known:?}");
    }
    let scan = imports("cli::scan", &modules["cli::scan"], &known);
    assert!(scan.contains("cli::failure"), "cli::scan imports {scan:?}");
    assert!(scan.contains("studies::scan"), "cli::scan imports {scan:?}");
    let main = imports("main", &modules["main"], &known);
    assert!(main.contains("cli::commands"), "main imports {main:?}");
}
