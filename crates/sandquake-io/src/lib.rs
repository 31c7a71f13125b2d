//! HDF5 I/O for sandquake: the run output file (schema in `docs/output.md`) and the cache of
//! settled packings. Kept out of the core crate so the core builds without HDF5.

pub mod checkpoint;
pub mod output;
pub mod packing_cache;
pub mod preflight;
pub mod vtk;

pub use output::{OutputWriter, RunStatus};
pub use packing_cache::{load_or_settle, read_packing, write_packing};

/// HDF5 writes in progress in this process, and the exit code asked for while one was
/// ([`exit_after_writes`]; 0: none).
static WRITES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
static EXIT_AFTER: std::sync::atomic::AtomicI32 = std::sync::atomic::AtomicI32::new(0);

/// Held while an output or checkpoint write is in progress (see [`exit_after_writes`]).
pub struct Writing;

impl Writing {
    /// Marks a write in progress until the guard is dropped. If an exit was asked for already,
    /// the write does not start: the process ends (or waits for the writes in progress to end
    /// it).
    pub fn start() -> Self {
        WRITES.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        if EXIT_AFTER.load(std::sync::atomic::Ordering::SeqCst) != 0 {
            // the last write out ends the process: this one, now, or one in progress
            drop(Writing);
            loop {
                std::thread::park();
            }
        }
        Writing
    }
}

impl Drop for Writing {
    fn drop(&mut self) {
        if WRITES.fetch_sub(1, std::sync::atomic::Ordering::SeqCst) == 1 {
            let code = EXIT_AFTER.load(std::sync::atomic::Ordering::SeqCst);
            if code != 0 {
                std::process::exit(code);
            }
        }
    }
}

/// Ends the process with `code` now, or, when an HDF5 write is in progress, as soon as it is
/// done: what the command line's second interrupt does, so that it never leaves a file torn
/// mid-write.
pub fn exit_after_writes(code: i32) {
    EXIT_AFTER.store(code, std::sync::atomic::Ordering::SeqCst);
    if WRITES.load(std::sync::atomic::Ordering::SeqCst) == 0 {
        std::process::exit(code);
    }
}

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
