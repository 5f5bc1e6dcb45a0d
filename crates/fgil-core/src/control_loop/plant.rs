//! What a control loop drives.

use crate::error::CoreError;

/// One control tick: index `k`, and its time `k · T` in nanoseconds and seconds (computed from
/// `k`, never accumulated, so that tick times are exact and identical on every plant).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tick {
    /// Tick index.
    pub k: u64,
    /// `k · T` [ns].
    pub t_ns: u64,
    /// `k · T` [s].
    pub t_secs: f64,
}

/// The follower: the arm that writes (the only arm outside teleoperation).
pub const FOLLOWER: usize = 0;
/// The leader of bilateral teleoperation, which the operator moves.
pub const LEADER: usize = 1;

/// The robot arm(s) the loop reads and commands once per tick, in the order `read` (each arm)
/// → (controller) → `write` (each arm) → `advance`; `arm` is [`FOLLOWER`] or [`LEADER`]. A simulator steps its physics in `advance`; a real arm's driver
/// reads and writes its bus in `read` and `write` and has nothing to do in `advance` (its
/// clock waits). Errors are the plant's own (a communication error, a non-finite state).
pub trait Plant {
    /// The error of this plant; core errors (of the observers, the controller) convert into it.
    type Error: From<CoreError>;
    /// Encoder angles of `arm` at `tick` into `theta_rad` (one per axis) [rad].
    fn read(&mut self, arm: usize, tick: Tick, theta_rad: &mut [f64]) -> Result<(), Self::Error>;
    /// Applies the joint torque references of `arm` at `tick` [N·m].
    fn write(&mut self, arm: usize, tick: Tick, tau_ref_nm: &[f64]) -> Result<(), Self::Error>;
    /// Lets one control period pass.
    fn advance(&mut self, tick: Tick) -> Result<(), Self::Error>;
}
