//! The errors of the study: a run's, a setting's or a file's (the simulator's own errors carried inside).

use fgil_sim::SimError;

/// What went wrong in a dataset, a run, its scores or the study.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// A setting or an input out of range, or a run that cannot be done as asked.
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
}

/// Result of the study.
pub type StudyResult<T> = std::result::Result<T, StudyError>;

/// A block's refusal, as the simulator reports it.
impl From<fgil_core::CoreError> for StudyError {
    fn from(e: fgil_core::CoreError) -> Self {
        Self::Sim(e.into())
    }
}

/// A log's error, as the simulator reports it (a file's problem names the file).
impl From<fgil_log::LogError> for StudyError {
    fn from(e: fgil_log::LogError) -> Self {
        Self::Sim(e.into())
    }
}
