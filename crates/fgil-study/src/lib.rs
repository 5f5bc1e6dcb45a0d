//! # fgil-study
//!
//! The paper's study in simulation: datasets of demonstrations ([`session`]), autonomous runs
//! as requests with their scores ([`runs`]), evaluation rollouts without files, batched
//! ([`evaluate`]), drawing metrics ([`metrics`]), rasters and PNGs
//! ([`render`]), SVG charts ([`svg`]) and the experiments of the paper with their report
//! ([`experiment`]). Its errors ([`error::StudyError`]) are a run's, a setting's or a file's,
//! the simulator's carried inside.

pub mod error;
pub mod evaluate;
pub mod experiment;
pub mod metrics;
pub mod pool;
pub mod render;
pub mod runs;
pub mod session;
pub mod svg;

/// The error of a run or teaching interrupted before its first tick: it wrote nothing (no
/// empty log under the final name or a partial one), and the previous outputs stay.
pub(crate) fn interrupted_before_the_first_tick() -> error::StudyError {
    error::StudyError::Config("interrupted before the first tick: nothing written".into())
}
