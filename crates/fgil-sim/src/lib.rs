//! # fgil-sim
//!
//! The CRANE-X7 in rapier, holding a pen over a whiteboard ([`plant`], [`board`]), driven by a
//! simulated operator ([`operator`], [`font`]) in bilateral teleoperation or direct teaching
//! ([`scene`]), or by the hierarchical runtime ([`autonomous`]): every mode is fgil-core's
//! control loop with the simulator as its plant ([`sim_plant`]), logged through fgil-log.
//!
//! ## Limitations
//! - Only revolute joints are simulated; the arm has no colliders (links may pass through each
//!   other and the board; only the pen nib touches the board, through its spring).

mod arm;
mod auto_sink;
pub mod autonomous;
pub mod batch;
pub mod board;
pub mod convert;
pub mod error;
pub mod frames;
mod log_tick;
mod nib;
mod observation;
pub mod operator;
pub mod plant;
mod run_parts;
pub mod scene;
pub mod sim_plant;
mod teach_sink;
pub mod trial_summary;
pub mod units;

pub use error::{SimError, SimResult};
