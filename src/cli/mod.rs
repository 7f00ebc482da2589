//! The `isdlab` binary's modules: arguments, shared plumbing, commands.

pub mod args;
pub mod commands;
pub mod failure;
pub mod networks;
pub mod reproduce;
pub mod scan;
