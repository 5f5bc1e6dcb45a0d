//! # fgil-log
//!
//! One trial, one MCAP file: ROS 2 messages (`ros2msg` schemas, CDR payloads) in lz4 chunks
//! with indexes ([`write`]), read back as columns of numbers ([`read`]); every output written
//! under a temporary name and renamed when complete ([`staged`]). Topics and schemas:
//! `docs/logs.md`.
//!
//! It depends on fgil-core (the arm's state type, bounded input) and `mcap`, never on the
//! simulator: a reader of real-arm logs does not build rapier.
//!
//! ## Limitations
//! - The reader decodes the topics this crate writes; other ROS 2 schemas are skipped.

pub mod cdr;
pub mod error;
pub mod nn_step;
pub mod read;
pub mod record;
pub mod staged;
mod view;
pub mod write;

pub use error::{LogError, LogResult};
pub use write::{Topic, TrialLog};
