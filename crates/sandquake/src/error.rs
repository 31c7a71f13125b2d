//! The core's error type. Every variant carries a message a user can act on; the Python layer
//! maps each variant to its own exception class.

use thiserror::Error;

/// Errors raised by the core.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    /// The case file (or a file it names) is malformed, has an unknown key, or a value out of
    /// range. `file`, `location` (when the file has the key) and `key` name where; `message`
    /// says what is allowed.
    #[error("{file}{}: key `{key}`: {message}", location.map(|l| format!(":{}:{}", l.line, l.column)).unwrap_or_default())]
    Case { file: String, key: String, location: Option<Location>, message: String },

    /// A setting would make the explicit scheme unstable (time step above a stability limit).
    #[error("unstable setting: {0}")]
    Unstable(String),

    /// The run blew up: a non-finite value, a too-large overlap or a too-fast particle.
    #[error("run stopped at step {step} (t = {time:.9} s): particle {particle}: {quantity} = {value:.6e} (limit {limit:.6e}). {hint}")]
    BlowUp { step: u64, time: f64, particle: usize, quantity: String, value: f64, limit: f64, hint: String },

    /// An input file (a case, a packing, an accelerogram, a run's output read back) could not
    /// be read.
    #[error("{path}: {message}")]
    Input { path: String, message: String },

    /// An output file (the run's HDF5 output, a checkpoint, the packing cache, an export)
    /// could not be written.
    #[error("{path}: {message}")]
    Output { path: String, message: String },

    /// A call from the API with arguments that do not fit (array lengths, indices).
    #[error("invalid argument: {0}")]
    InvalidArgument(String),

    /// A checkpoint that cannot be resumed: not one, torn, or of another build.
    #[error("checkpoint: {0}")]
    Checkpoint(String),

    /// The run was interrupted from outside (Ctrl-C) between two steps.
    #[error("interrupted at step {step} (t = {time:.6} s)")]
    Interrupted { step: u64, time: f64 },
}

/// A place in a text file: 1-based line and column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Location {
    pub line: usize,
    pub column: usize,
}

/// Result alias of the core.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// A case error at a key whose place in the file is not known (a value read from a file
    /// the case names, an API argument).
    pub fn case(file: impl Into<String>, key: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Case { file: file.into(), key: key.into(), location: None, message: message.into() }
    }
}
