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

/// A drawing the font cannot make, as the simulator reports it.
impl From<fgil_font::FontError> for StudyError {
    fn from(e: fgil_font::FontError) -> Self {
        Self::Sim(e.into())
    }
}

/// A block's refusal, as the simulator reports it.
impl From<fgil_core::CoreError> for StudyError {
    fn from(e: fgil_core::CoreError) -> Self {
        Self::Sim(e.into())
    }
}

/// A log's error keeps its kind, as the simulator's does: a file's problem is a
/// [`StudyError::File`] (Python's `LogError`), a log lacking what is needed a setting's.
impl From<fgil_log::LogError> for StudyError {
    fn from(e: fgil_log::LogError) -> Self {
        match e {
            fgil_log::LogError::File { path, message } => Self::File { path, message },
            fgil_log::LogError::Content(m) => Self::Config(m),
        }
    }
}
