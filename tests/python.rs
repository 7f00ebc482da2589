//! The Python package (python/): builds it into a virtual environment
//! under target/ with `pip install ./python`, as a user does (its build
//! requirements installed in the venv first, so without build isolation),
//! and runs its pytest suite (python/tests) against this build's binary. The suite's own output (the Python tests that ran) goes to the
//! terminal.
//!
//! Without Python 3 (with venv and pip) the test says SKIPPED and passes,
//! except under CI (`CI=true`), where it fails. `ISDLAB_PYTHON` names the
//! interpreter (default `python3`). The venv (target/python-venv) and the
//! package's build (target/python-build) are kept between runs.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn under_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true" || v == "1")
}

/// Runs `cmd`, its output to the terminal; the status and what ran.
fn run(cmd: &mut Command) -> Result<(), String> {
    let shown = format!("{cmd:?}");
    let status = cmd
        .stdout(Stdio::inherit())
        .stderr(Stdio::inherit())
        .status()
        .map_err(|e| format!("{shown}: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("{shown}: {status}"))
    }
}

/// Whether `python` runs and has venv.
fn has_venv(python: &str) -> bool {
    Command::new(python)
        .args(["-c", "import venv, ensurepip"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

#[test]
fn the_python_package_builds_with_pip_and_its_suite_passes() {
    let python = std::env::var("ISDLAB_PYTHON").unwrap_or_else(|_| "python3".into());
    if !has_venv(&python) {
        let why = format!("{python} with venv and ensurepip is not available");
        assert!(
            !under_ci(),
            "under CI the Python package must be tested: {why}"
        );
        eprintln!("SKIPPED the_python_package_builds_with_pip_and_its_suite_passes: {why}");
        return;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let target = root.join("target");
    let venv = target.join("python-venv");
    let bin = venv.join("bin");
    let vpython: PathBuf = bin.join("python");
    if !vpython.exists() {
        run(Command::new(&python).args(["-m", "venv"]).arg(&venv)).expect("venv");
    }
    let pip = |args: &[&str]| {
        run(Command::new(&vpython)
            .args(["-m", "pip", "--disable-pip-version-check", "-q"])
            .args(args))
    };
    // What the build and the suite need, by name (pip skips what is there).
    pip(&[
        "install",
        "maturin>=1.7,<2",
        "numpy",
        "pytest",
        "pymoo>=0.6",
    ])
    .expect("pip install of the build and test requirements");
    // The package, as a user installs it (the build requirements are in the
    // venv already). Its Rust build has a target directory of its own: the
    // outer `cargo test` holds this one.
    run(Command::new(&vpython)
        .args([
            "-m",
            "pip",
            "--disable-pip-version-check",
            "-q",
            "install",
            "--no-build-isolation",
            "--force-reinstall",
            "--no-deps",
        ])
        .arg(root.join("python"))
        .env("CARGO_TARGET_DIR", target.join("python-build"))
        .env("VIRTUAL_ENV", &venv)
        .env(
            "PATH",
            format!(
                "{}:{}",
                bin.display(),
                std::env::var("PATH").unwrap_or_default()
            ),
        ))
    .expect("pip install ./python");
    run(Command::new(&vpython)
        .args(["-m", "pytest", "-v", "-p", "no:cacheprovider"])
        .arg(root.join("python").join("tests"))
        .env("ISDLAB_BIN", env!("CARGO_BIN_EXE_isdlab"))
        .current_dir(&target))
    .expect("the Python package's pytest suite");
}
