//! The driver's one error type.

use crate::bus::BusError;
use fgil_core::CoreError;

/// Why the hardware cannot run.
#[derive(Debug, thiserror::Error)]
pub enum HwError {
    /// The bus failed.
    #[error(transparent)]
    Bus(#[from] BusError),
    /// A core block refused its input.
    #[error(transparent)]
    Core(#[from] CoreError),
    /// The arm is not the one expected, or not where expected.
    #[error("{0}")]
    Setup(String),
    /// The record or the log.
    #[error(transparent)]
    Log(#[from] fgil_log::LogError),
    /// The log's writer thread failed (its own error is reported when the run has ended).
    #[error("log: the log writer failed")]
    LogWriter,
}
