//! The command that resumes this run, as a POSIX shell reads it.

use isdlab::app::slurm::shell_quote;

/// The command line that resumes this run: the arguments as given, with
/// `--resume` added.
pub fn resume_command() -> String {
    let mut args: Vec<String> = std::env::args_os()
        .map(|a| a.to_string_lossy().to_string())
        .collect();
    if !args.iter().any(|a| a == "--resume") {
        args.push("--resume".into());
    }
    args.iter()
        .map(|a| shell_quote(a))
        .collect::<Vec<_>>()
        .join(" ")
}
