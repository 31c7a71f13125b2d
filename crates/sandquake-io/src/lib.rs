//! HDF5 I/O for sandquake: the run output file (schema in `docs/output.md`) and the cache of
//! settled packings. Kept out of the core crate so the core builds without HDF5.

pub mod checkpoint;
pub mod output;
pub mod packing_cache;
pub mod preflight;
pub mod vtk;

pub use output::{OutputWriter, RunStatus};
pub use packing_cache::{load_or_settle, read_packing, write_packing};

/// Writes (or overwrites) a scalar attribute.
pub(crate) fn scalar_attr<T: hdf5::H5Type>(loc: &hdf5::Location, name: &str, value: &T) -> hdf5::Result<()> {
    match loc.attr(name) {
        Ok(a) => a.write_scalar(value),
        Err(_) => loc.new_attr::<T>().create(name)?.write_scalar(value),
    }
}

/// Writes (or overwrites) a string attribute.
pub(crate) fn string_attr(loc: &hdf5::Location, name: &str, value: &str) -> hdf5::Result<()> {
    let v: hdf5::types::VarLenUnicode = value.parse().map_err(|e| hdf5::Error::from(format!("{e:?}")))?;
    scalar_attr(loc, name, &v)
}

/// Converts an HDF5 error into the core's I/O error for `path`.
pub(crate) fn io_err(path: &std::path::Path, e: impl std::fmt::Display) -> sandquake::Error {
    sandquake::Error::Io { path: path.display().to_string(), message: format!("HDF5: {e}") }
}
