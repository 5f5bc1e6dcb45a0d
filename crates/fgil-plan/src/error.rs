//! The errors of the planner: a text, a size or a place it cannot plan, or its output's folder.

use fgil_sim::SimError;

/// What went wrong while planning or writing a plan.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// A setting or an input out of range, or a plan that cannot be done as asked.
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

/// Result of the planner.
pub type PlanResult<T> = std::result::Result<T, PlanError>;

/// A drawing the font cannot make, as the simulator reports it.
impl From<fgil_font::FontError> for PlanError {
    fn from(e: fgil_font::FontError) -> Self {
        Self::Sim(e.into())
    }
}

/// A block's refusal, as the simulator reports it.
impl From<fgil_core::CoreError> for PlanError {
    fn from(e: fgil_core::CoreError) -> Self {
        Self::Sim(e.into())
    }
}

/// A log's error keeps its kind, as the simulator's does: a file's problem is a
/// [`PlanError::File`] (Python's `LogError`), a log lacking what is needed a setting's.
impl From<fgil_log::LogError> for PlanError {
    fn from(e: fgil_log::LogError) -> Self {
        match e {
            fgil_log::LogError::File { path, message } => Self::File { path, message },
            fgil_log::LogError::Content(m) => Self::Config(m),
        }
    }
}
