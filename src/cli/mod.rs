//! The `isdlab` binary's modules, bottom up: arguments (clap), shell
//! quoting, the error with its exit status, stdout that never panics, the run flags as library
//! settings, backends and progress bars, then the commands.

pub mod args;
pub mod backend;
pub mod check;
pub mod commands;
pub mod design;
pub mod failure;
pub mod networks;
pub mod optimize;
pub mod out;
pub mod reproduce;
pub mod run;
pub mod scan;
pub mod shell;
