//! # fgil-plan
//!
//! A planned upper layer: write any text without a teaching. The stroke font's strokes
//! ([`fgil_sim::font`]) become a nib path on the board — hover, press, write, lift, travel —
//! timed rest to rest under speed and acceleration limits ([`path`]); differential inverse
//! kinematics solved as a QP at every network step turns it into a joint trajectory within
//! the joint limits, the twist joint locked ([`joints`]); the result is written as an
//! upper-layer record ([`record`]) that `fgil-sim run`/`playback` take like a teaching.
//!
//! ## Limitations
//! - The board is the simulator's plane: the writable area is what the arm reaches with the
//!   pen normal to it (an unreachable point is refused with where it is), not a board size.
//! - The path is planned for the nib pressed a fixed depth into its spring; the pressing force
//!   is the lower layer's to produce.

pub mod error;
pub mod joints;
pub mod path;
pub mod record;

pub use joints::{joint_path, JointPath};
pub use path::{nib_path, NibPath, PathPoint, PlanParams, Spin};
pub use record::{check_plan_output, plan_text, write_plan, TextPlan, MAX_TEXT_CHARS};
