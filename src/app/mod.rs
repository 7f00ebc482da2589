//! The commands' work that is more than one study and its report, as
//! library functions with a typed request and outcome: the binary parses
//! its arguments into a request, calls one function and prints what it
//! returns, so a script or the Python package does the same without the
//! command line.
//!
//! * [`merge`]: the shards of a scan or a network search put back
//!   together.
//! * [`slurm`]: a Slurm job-array script over the shards of a scan or a
//!   network search.

pub mod merge;
pub mod slurm;
