//! Errors of the log crate.

use thiserror::Error;

/// What went wrong writing or reading a log, with where.
#[derive(Debug, Error)]
pub enum LogError {
    /// A file could not be written or read, or is not a valid log.
    #[error("{path}: {message}")]
    File {
        /// File concerned.
        path: String,
        /// What happened.
        message: String,
    },
    /// A log is valid MCAP but lacks what a trial needs (e.g. a metadata key).
    #[error("{0}")]
    Content(String),
}

/// Result of the log crate.
pub type LogResult<T> = std::result::Result<T, LogError>;
