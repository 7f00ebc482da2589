//! Standard output that never panics: every line the commands print goes
//! through [`write_stdout`] (the `outln!` and `out!` macros), so a full
//! disk behind stdout (`> /dev/full`) is an error naming stdout (exit
//! status 1) instead of a panic, and a closed pipe ends the command as
//! it ends a Unix filter: SIGPIPE's default action (`main`), or, where
//! SIGPIPE is ignored, exit status 141 without a message.

use std::io::Write;

use super::failure::Failure;

/// The failure of a write to stdout: quiet with status 141 for a closed
/// pipe (128 + SIGPIPE, what the shell reports for a killed filter), and
/// an error naming stdout otherwise.
pub fn stdout_failure(e: std::io::Error) -> Failure {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        Failure {
            code: 141,
            message: String::new(),
        }
    } else {
        Failure::failed(format!("writing to stdout: {e}"))
    }
}

/// Writes `args` to stdout.
pub fn write_stdout(args: std::fmt::Arguments) -> Result<(), Failure> {
    std::io::stdout()
        .lock()
        .write_fmt(args)
        .map_err(stdout_failure)
}

/// A command's result: `json` on one line with `--json`, else `text` as
/// it is.
pub fn print_result(
    as_json: bool,
    json: impl std::fmt::Display,
    text: impl std::fmt::Display,
) -> Result<(), Failure> {
    match as_json {
        true => write_stdout(format_args!("{json}\n")),
        false => write_stdout(format_args!("{text}")),
    }
}

/// Each of `lines` on a line of its own.
pub fn print_lines<L: std::fmt::Display>(
    lines: impl IntoIterator<Item = L>,
) -> Result<(), Failure> {
    lines
        .into_iter()
        .try_for_each(|l| write_stdout(format_args!("{l}\n")))
}

/// Flushes stdout (what is left of a last line without a newline).
pub fn flush_stdout() -> Result<(), Failure> {
    std::io::stdout().lock().flush().map_err(stdout_failure)
}

/// `println!` that returns the failure instead of panicking (use with `?`).
macro_rules! outln {
    () => {
        $crate::cli::out::write_stdout(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::cli::out::write_stdout(format_args!("{}\n", format_args!($($arg)*)))
    };
}

/// `print!` that returns the failure instead of panicking (use with `?`).
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::cli::out::write_stdout(format_args!($($arg)*))
    };
}

pub(crate) use {out, outln};
