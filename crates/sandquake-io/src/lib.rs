//! HDF5 I/O for sandquake: the run output file (schema in `docs/output.md`) and the cache of
//! settled packings. Kept out of the core crate so the core builds without HDF5.

pub mod output;
pub mod packing_cache;

pub use output::{OutputWriter, RunStatus};
pub use packing_cache::{load_or_settle, read_packing, write_packing};

/// Converts an HDF5 error into the core's I/O error for `path`.
pub(crate) fn io_err(path: &std::path::Path, e: impl std::fmt::Display) -> sandquake::Error {
    sandquake::Error::Io { path: path.display().to_string(), message: format!("HDF5: {e}") }
}
