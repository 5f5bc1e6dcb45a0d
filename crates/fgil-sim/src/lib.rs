//! # fgil-sim
//!
//! The CRANE-X7 in rapier, holding a pen over a whiteboard, driven by a simulated operator
//! (bilateral teleoperation or direct teaching), logged to MCAP; autonomous runs of the
//! hierarchical runtime ([`autonomous`], [`runs`]) and the paper's study ([`experiment`]).
//!
//! ## Limitations
//! - Only revolute joints are simulated; the arm has no colliders (links may pass through each
//!   other and the board; only the pen nib touches the board, through its spring).

mod auto_sink;
pub mod autonomous;
pub mod board;
pub mod cdr;
pub mod convert;
pub mod error;
pub mod experiment;
pub mod font;
pub mod ik;
pub mod log;
mod log_tick;
pub mod metrics;
pub mod operator;
pub mod plant;
pub mod read;
pub mod render;
pub mod runs;
pub mod scene;
pub mod session;
pub mod sim_plant;
pub mod staged;
pub mod svg;
mod teach_sink;
pub mod units;

pub use error::{SimError, SimResult};
