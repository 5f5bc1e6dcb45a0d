//! The outer loop of the hierarchical runtime: the seam where the paper's PID sits.

use crate::blocks::pid::NnPid;
use crate::error::Result;

/// Once per NN step, from the upper layer's target at `k + 1` and a feedback (the network's
/// prediction of it, or the measured state: `PidFeedback`), a correction `u_{k+1}`, `u̇_{k+1}`
/// that the runtime adds to the chunk's end before it reaches the network:
///
/// ```text
/// θ^upper = θ_end + u_{k+1},   θ̇^upper = θ̇_end + u̇_{k+1}   (learned axes)
/// ```
///
/// The paper's law is the PID of its eq. 1 ([`NnPid`]); another (a force-aware term, an
/// iterative correction) implements this trait and is handed to
/// [`NnRuntime::set_outer_loop`](super::NnRuntime::set_outer_loop). Real-time code: no
/// allocation, lock or blocking in `step`.
pub trait OuterLoop: Send + Sync + std::fmt::Debug {
    /// One NN step (every slice one value per learned axis, rad and rad/s); on a non-finite
    /// input nothing is updated.
    fn step(
        &mut self,
        theta_target: &[f64],
        theta_feedback: &[f64],
        omega_target: &[f64],
        omega_feedback: &[f64],
    ) -> Result<()>;

    /// The correction `u` [rad].
    fn u(&self) -> &[f64];

    /// Its rate `u̇` [rad/s].
    fn u_dot(&self) -> &[f64];

    /// Back to rest (no correction, no memory).
    fn reset(&mut self);
}

impl OuterLoop for NnPid {
    fn step(
        &mut self,
        theta_target: &[f64],
        theta_feedback: &[f64],
        omega_target: &[f64],
        omega_feedback: &[f64],
    ) -> Result<()> {
        NnPid::step(
            self,
            theta_target,
            theta_feedback,
            omega_target,
            omega_feedback,
        )
    }

    fn u(&self) -> &[f64] {
        NnPid::u(self)
    }

    fn u_dot(&self) -> &[f64] {
        NnPid::u_dot(self)
    }

    fn reset(&mut self) {
        NnPid::reset(self);
    }
}
