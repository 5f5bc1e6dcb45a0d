//! Where the loop reports each tick (a log, metrics), after the timed control code.

use super::plant::{Plant, Tick};
use crate::blocks::controller::ArmState;
use crate::runtime::Fault;

/// What the loop ran at a network step, as plain data borrowed from the runtime's buffers
/// (the learned axes, in the network's order).
#[derive(Clone, Copy)]
pub struct NnStep<'a> {
    /// The PID's target: the upper layer's point of this step (angles, velocities).
    pub target: (&'a [f64], &'a [f64]),
    /// The network's upper-layer input (the chunk's end corrected by the PID).
    pub upper_input: (&'a [f64], &'a [f64]),
    /// The network's prediction of the next state: angles, velocities, torques.
    pub prediction: &'a [f64],
    /// The command held until the next step (all axes).
    pub command: crate::blocks::controller::Reference<'a>,
    /// The PID's output `(u, u̇)`.
    pub pid: (&'a [f64], &'a [f64]),
    /// An input channel that left the training range this step, and how far [σ].
    pub ood_entered: Option<(usize, f64)>,
}

/// What produced the command at a network step.
#[derive(Clone, Copy)]
pub enum NnView<'a> {
    /// The hierarchical runtime.
    Network(NnStep<'a>),
    /// Playback: the reference of this tick.
    Playback {
        /// Reference angles [rad].
        theta_rad: &'a [f64],
        /// Reference velocities [rad/s].
        omega_rad_s: &'a [f64],
    },
}

/// One tick as the loop ran it: plain data, borrowed from the loop's preallocated buffers.
#[derive(Clone, Copy)]
pub struct TickRecord<'a> {
    /// The tick.
    pub tick: Tick,
    /// The observers' state after sensing (θ, θ̇, τ̂^dis, τ̂^res).
    pub state: ArmState<'a>,
    /// The torque references sent to the plant [N·m].
    pub tau_ref_nm: &'a [f64],
    /// The leader's state and torque references (bilateral teleoperation).
    pub leader: Option<(ArmState<'a>, &'a [f64])>,
    /// Wall time from sensing to the committed command [s].
    pub compute_secs: f64,
    /// The period since the previous tick began, by the loop's clock (the nominal one at the
    /// first tick; simulated time against a simulator) [s].
    pub period_secs: f64,
    /// At a network step: what produced the command (none in direct teaching).
    pub nn: Option<NnView<'a>>,
    /// A fault that began at this tick (the arm now brakes).
    pub new_fault: Option<Fault>,
}

/// Receives the loop's events and ticks. Called outside the timed control code; it may
/// allocate or block (a log writer), which the control tick itself never does.
pub trait LoopSink<P: Plant> {
    /// A line on the event channel (start, interrupted, …) at `tick`.
    fn event(&mut self, tick: Tick, text: &str) -> Result<(), P::Error>;
    /// One tick, after the plant advanced; `plant` gives what only it knows (applied torques,
    /// a simulator's ground truth).
    fn record(&mut self, rec: &TickRecord<'_>, plant: &P) -> Result<(), P::Error>;
}
