//! The `isdlab` command line: parse, call the library, print.
//!
//! Exit status: 0 success, 2 bad input (unknown name, value out of range,
//! unreadable config), 1 any other failure.

mod cli;

use std::process::ExitCode;

use clap::Parser;

use cli::args::{Cli, Command};
use cli::commands::{bench, config, crosscheck, simulate, topology};
use cli::optimize::optimize;

/// Gives the Vulkan loader and Mesa a private runtime directory when the
/// environment has none (a batch job, a container, `sudo`), so that stderr
/// holds only isdlab's own messages: they print "XDG_RUNTIME_DIR is
/// invalid or not set" otherwise. Runs first, while the process has one
/// thread.
#[cfg(unix)]
fn runtime_dir_for_the_vulkan_loader() {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let uid = std::fs::metadata("/proc/self")
        .map(|m| m.uid())
        .unwrap_or(0);
    // Not a symbolic link (another user could plant one), a directory of
    // ours, private.
    let usable = |p: &std::path::Path| {
        std::fs::symlink_metadata(p)
            .is_ok_and(|m| m.is_dir() && m.uid() == uid && m.mode() & 0o077 == 0)
    };
    if std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| usable(std::path::Path::new(&d))) {
        return;
    }
    let dir = std::env::temp_dir().join(format!("isdlab-runtime-{uid}"));
    let _ = std::fs::create_dir(&dir);
    let own_dir = std::fs::symlink_metadata(&dir).is_ok_and(|m| m.is_dir() && m.uid() == uid);
    if own_dir
        && std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).is_ok()
        && usable(&dir)
    {
        std::env::set_var("XDG_RUNTIME_DIR", &dir);
    }
}

#[cfg(not(unix))]
fn runtime_dir_for_the_vulkan_loader() {}

/// Names the argument that is not UTF-8, and its flag: clap's own message
/// says only that one of them is.
fn non_utf8_argument() -> String {
    let args: Vec<std::ffi::OsString> = std::env::args_os().collect();
    let Some(k) = args.iter().position(|a| a.to_str().is_none()) else {
        return "an argument is not valid UTF-8".into();
    };
    let whole = args[k].to_string_lossy().to_string();
    let (flag, bad) = match whole.split_once('=') {
        Some((f, v)) if f.starts_with("--") && !f.contains('\u{FFFD}') => {
            (f.to_string(), v.to_string())
        }
        _ => match args[..k].last().and_then(|a| a.to_str()) {
            Some(prev) if prev.starts_with('-') && k > 1 => (prev.to_string(), whole.clone()),
            _ => (format!("argument {k}"), whole.clone()),
        },
    };
    format!(
        "{flag}: the value {:?} is not valid UTF-8 (shown with � for the bad bytes); give it as UTF-8 text",
        isdlab::validate::excerpt(&bad, 80)
    )
}

/// A closed stdout (`isdlab networks … | head -1`) ends isdlab quietly,
/// as it ends `cat` or `seq`: the default action of SIGPIPE, which Rust's
/// start-up sets to "ignore" (every print would then fail with EPIPE and
/// panic). The shell reports status 141 (128 + SIGPIPE). Result files are
/// written before anything is printed, and atomically.
#[cfg(unix)]
fn end_quietly_on_a_closed_stdout() {
    // SAFETY: called first in main, while the process has one thread;
    // SIG_DFL is a valid disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(not(unix))]
fn end_quietly_on_a_closed_stdout() {}

fn main() -> ExitCode {
    end_quietly_on_a_closed_stdout();
    runtime_dir_for_the_vulkan_loader();
    // Bare `isdlab` is `isdlab simulate` on its defaults.
    let command = match Cli::try_parse() {
        Ok(cli) => cli.command.unwrap_or_else(Cli::bare),
        Err(e) if e.kind() == clap::error::ErrorKind::InvalidUtf8 => {
            eprintln!("isdlab: error: {}", non_utf8_argument());
            return ExitCode::from(2);
        }
        Err(e) if !e.use_stderr() => {
            // --help and --version: to stdout, whose failure is an error
            // naming it (a full disk), or quiet on a closed pipe.
            let written = e
                .print()
                .map_err(cli::out::stdout_failure)
                .and_then(|()| cli::out::flush_stdout());
            return match written {
                Ok(()) => ExitCode::from(e.exit_code() as u8),
                Err(f) => fail(f),
            };
        }
        Err(e) => e.exit(),
    };
    let result = match command {
        Command::Simulate(a) => simulate(a),
        Command::Topology(a) => topology(a),
        Command::Bench(a) => bench(a),
        Command::Crosscheck(a) => crosscheck(a),
        Command::Optimize(a) => optimize(a),
        Command::Networks(a) => cli::networks::networks(a),
        Command::Scan(a) => cli::scan::scan(a),
        Command::Merge(a) => cli::scan::merge(a),
        Command::SlurmScript(a) => cli::scan::slurm_script(a),
        Command::Reproduce(a) => cli::reproduce::reproduce(a),
        Command::Config(a) => config(a),
        Command::Design(a) => cli::design::design(a),
        Command::Check(a) => cli::check::check(a),
    };
    // What a command printed last may wait in stdout's buffer: its
    // failure is the command's.
    match result.and_then(|()| cli::out::flush_stdout()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => fail(f),
    }
}

/// Reports `f` on stderr (nothing for a quiet one: a closed stdout) and
/// gives its exit status.
fn fail(f: cli::failure::Failure) -> ExitCode {
    if !f.message.is_empty() {
        eprintln!("isdlab: error: {}", f.message);
    }
    ExitCode::from(f.code)
}
