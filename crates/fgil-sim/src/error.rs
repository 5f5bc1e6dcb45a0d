//! Errors of the simulator library.

use thiserror::Error;

/// What went wrong in the simulator, with where.
#[derive(Debug, Error)]
pub enum SimError {
    /// The URDF does not describe a robot the simulator can build.
    #[error("URDF: {0}")]
    Urdf(String),
    /// A setting or an input is out of range.
    #[error("{0}")]
    Config(String),
    /// A drawing the stroke font cannot make (a glyph, a shape, an empty text).
    #[error(transparent)]
    Font(#[from] fgil_font::FontError),
    /// A control block refused its input.
    #[error(transparent)]
    Core(#[from] fgil_core::CoreError),
    /// Writing or reading a log.
    #[error("{path}: {message}")]
    Log {
        /// File concerned.
        path: String,
        /// What happened.
        message: String,
    },
}

/// Result of the simulator library.
pub type SimResult<T> = std::result::Result<T, SimError>;

/// A log error keeps its text and its kind: a file's problem stays [`SimError::Log`] (Python's
/// `LogError`), a log lacking what a trial needs stays [`SimError::Config`].
impl From<fgil_log::LogError> for SimError {
    fn from(e: fgil_log::LogError) -> Self {
        match e {
            fgil_log::LogError::File { path, message } => SimError::Log { path, message },
            fgil_log::LogError::Content(m) => SimError::Config(m),
        }
    }
}
