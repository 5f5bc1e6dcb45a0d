//! The errors of the stability map: a setting's, a file's, or a run's (the study's and the simulator's carried inside).

use fgil_sim::SimError;

/// What went wrong in a map, a sweep or their figures.
#[derive(Debug, thiserror::Error)]
pub enum StabilityError {
    /// A setting or an input out of range, or a map that cannot be done as asked.
    #[error("{0}")]
    Config(String),
    /// A file or folder that could not be read or written.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: String,
        /// What happened.
        message: String,
    },
    /// The simulator refused (or a block, a log under it).
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A run of the study refused.
    #[error(transparent)]
    Study(#[from] fgil_study::error::StudyError),
}

/// Result of the stability map.
pub type StabilityResult<T> = std::result::Result<T, StabilityError>;

/// A block's refusal, as the simulator reports it.
impl From<fgil_core::CoreError> for StabilityError {
    fn from(e: fgil_core::CoreError) -> Self {
        Self::Sim(e.into())
    }
}

/// A log's error keeps its kind, as the simulator's does: a file's problem is a
/// [`StabilityError::File`] (Python's `LogError`), a log lacking what is needed a setting's.
impl From<fgil_log::LogError> for StabilityError {
    fn from(e: fgil_log::LogError) -> Self {
        match e {
            fgil_log::LogError::File { path, message } => Self::File { path, message },
            fgil_log::LogError::Content(m) => Self::Config(m),
        }
    }
}
