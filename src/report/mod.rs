//! Reports: what the studies' results look like on disk (CSV, JSON and PNG
//! files, each written atomically through [`crate::files`]).

pub mod design;
pub(crate) mod format;
pub mod liu2023;
pub mod networks;
pub mod optimize;
pub(crate) mod plots;
pub mod scan;
pub mod simulate;
