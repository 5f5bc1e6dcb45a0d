//! The hierarchical runtime of an autonomous run (SPEC §1), independent of the plant.
//!
//! Every NN step `k` (20 ms; the caller runs the 2 ms hybrid controller in between with the
//! held command of [`NnRuntime::command`]):
//!
//! ```text
//! chunk      every S steps (k0 = k), or every step when sliding: θ^u_{k0+1..k0+S}, θ̇^u_…
//! target     θ^u_k, θ̇^u_k                     (the upper point for this step)
//! PID        e_k = θ^u_k − θ̂_k, u_k, u̇_k      (θ̂_k: the prediction made at step k−1, eq. 1)
//! input      x_k = [θ_k, θ̇_k, τ^res_k, θ^u_end + u_k, θ̇^u_end + u̇_k]   (end = k0+S, held)
//! network    [ŝ_{k+1}, â_{k+1}] = NN(x_k)
//! command    (θ^cmd, θ̇^cmd, τ^cmd) = â_{k+1}, θ^cmd clamped inside the joint limits
//! ```
//!
//! The paper writes eq. 1 with `θ_{k+1} − θ̂_{k+1}`; the prediction for `k+1` exists only after
//! the network ran at `k`, so the causal reading compares the upper point of step `k` with the
//! prediction for step `k` (made at `k−1`). At `k = 0` the measured state stands in for both.
//!
//! Safety: a non-finite network input or output, an upper-layer error, or a measured angle
//! outside the joint limits latches a [`Fault`]; the command then brakes to a stop (hold the
//! angles measured at the fault, zero velocity and force) and stays there. `nn_step` does not
//! allocate: every buffer is sized in [`NnRuntime::new`].

mod lower;
mod ood;
mod outer;
mod upper;

pub use lower::LowerLayer;
pub use ood::{OodGuard, OodParams};
pub use outer::OuterLoop;
pub use upper::{RecordedUpper, UpperLayer};

use crate::blocks::controller::{ArmState, Reference};
use crate::blocks::filter::Discretization;
use crate::blocks::pid::{NnPid, NnPidGains};
use crate::error::{CoreError, Result};

/// What the lower layer sees of the upper layer between refreshes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum UpperHold {
    /// The chunk's last point, held until the next chunk (the paper).
    #[default]
    ChunkEnd,
    /// A chunk every NN step, so the input is always `S` steps ahead.
    Sliding,
}

/// What the PID compares the upper layer's target with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PidFeedback {
    /// The network's own prediction `θ̂_k, θ̂̇_k` (paper eq. 1). The PID then closes a loop
    /// through the network's prediction, which flips every NN step once
    /// `Kp·∂θ̂/∂θ^u` passes 1 (docs/stability.md).
    #[default]
    Prediction,
    /// The measured state `θ_k, θ̇_k` (an ordinary outer position loop around the network):
    /// not the paper's; it leaves the prediction out of the loop.
    Measured,
}

/// Settings of the runtime.
#[derive(Debug, Clone, PartialEq)]
pub struct RuntimeParams {
    /// The PID around the network; `None` runs the network alone.
    pub pid: Option<NnPidGains>,
    /// What the PID compares the target with (the paper: the prediction).
    pub pid_feedback: PidFeedback,
    /// Cutoff of the pseudo-derivative of `u` [Hz] (paper: 0.3).
    pub derivative_cutoff_hz: f64,
    /// NN step period [s].
    pub nn_period_secs: f64,
    /// Points per upper-layer chunk, S (paper: 10).
    pub chunk_steps: usize,
    /// Hold or slide.
    pub hold: UpperHold,
    /// Axis of each of the network's DOF (the CRANE-X7: all but the locked twist).
    pub learned_axes: Vec<usize>,
    /// (lower, upper) limit of every axis [rad].
    pub joint_limits_rad: Vec<(f64, f64)>,
    /// Commands stay this far inside the limits, one per axis [rad, or m on a linkage].
    pub limit_margins: Vec<f64>,
    /// Discretization of the PID's filters.
    pub discretization: Discretization,
    /// The out-of-distribution guard on the network's inputs.
    pub ood: OodParams,
}

impl RuntimeParams {
    /// The paper's settings (PID Kp 2.0, Ki 0, Kd 0.2; hold the chunk end) on an arm: its
    /// learned axes and command margin from its profile, within these joint limits.
    pub fn from_profile(p: &crate::robot::Profile, joint_limits_rad: Vec<(f64, f64)>) -> Self {
        Self {
            pid: Some(crate::blocks::pid::PAPER_PID_GAINS),
            pid_feedback: PidFeedback::Prediction,
            derivative_cutoff_hz: crate::blocks::pid::PID_DERIVATIVE_CUTOFF_HZ,
            nn_period_secs: crate::schedule::Rates::default().nn_period_secs(),
            chunk_steps: crate::schedule::UPPER_EVERY_NN as usize,
            hold: UpperHold::ChunkEnd,
            learned_axes: p.learned_axes(),
            joint_limits_rad,
            limit_margins: p.command_limit_margins(),
            discretization: Discretization::Tustin,
            ood: OodParams::default(),
        }
    }
}

impl RuntimeParams {
    /// Refuses settings the runtime cannot run (PID gains, OOD threshold, chunk length),
    /// naming the setting: what a caller checks before it creates any output.
    pub fn validate(&self) -> Result<()> {
        if let Some(g) = &self.pid {
            g.validate()?;
        }
        self.ood.validate()?;
        if self.chunk_steps == 0 {
            return Err(CoreError::InvalidParameter {
                block: "NnRuntime",
                name: "chunk_steps",
                value: 0.0,
                why: "must be >= 1",
            });
        }
        Ok(())
    }
}

/// Why the arm was stopped: by the runtime (at an NN step) or by the loop's safety
/// supervisor (at a control tick, [`crate::control_loop::Supervisor`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fault {
    /// The network produced NaN or ±inf.
    NonFiniteOutput {
        /// NN step.
        nn_step: u64,
        /// First bad output channel.
        channel: usize,
    },
    /// The network refused its input (NaN or ±inf in the state or the upper layer).
    NonFiniteInput {
        /// NN step.
        nn_step: u64,
    },
    /// The upper layer failed.
    UpperLayer {
        /// NN step.
        nn_step: u64,
    },
    /// A network input left the training range and the guard was asked to fault.
    OutOfDistribution {
        /// NN step.
        nn_step: u64,
        /// Input channel.
        channel: usize,
        /// Its distance from the training mean [training σ].
        sigma: f64,
    },
    /// A measured angle left its joint limits.
    JointLimit {
        /// NN step.
        nn_step: u64,
        /// Axis.
        axis: usize,
        /// The angle [rad].
        theta_rad: f64,
    },
    /// The supervisor's joint-limit guard: a measured angle left its limits.
    Joint {
        /// Control tick.
        tick: u64,
        /// The arm ([`crate::control_loop::FOLLOWER`] or [`crate::control_loop::LEADER`]).
        arm: usize,
        /// Axis.
        axis: usize,
        /// The angle [rad].
        theta_rad: f64,
    },
    /// The supervisor's velocity guard: an axis moved faster than its limit.
    Velocity {
        /// Control tick.
        tick: u64,
        /// The arm ([`crate::control_loop::FOLLOWER`] or [`crate::control_loop::LEADER`]).
        arm: usize,
        /// Axis.
        axis: usize,
        /// The velocity [rad/s].
        omega_rad_s: f64,
        /// Its limit [rad/s].
        limit_rad_s: f64,
    },
    /// The supervisor's saturation guard: an axis stayed at its torque limit too long.
    Saturation {
        /// Control tick.
        tick: u64,
        /// The arm ([`crate::control_loop::FOLLOWER`] or [`crate::control_loop::LEADER`]).
        arm: usize,
        /// Axis.
        axis: usize,
        /// The time at the limit allowed [s].
        secs: f64,
        /// Within this window [s].
        window_secs: f64,
        /// The command [N·m].
        tau_nm: f64,
    },
    /// The supervisor's tracking guard: an axis stood too far from what it tracks.
    Tracking {
        /// Control tick.
        tick: u64,
        /// The arm ([`crate::control_loop::FOLLOWER`] or [`crate::control_loop::LEADER`]).
        arm: usize,
        /// Axis.
        axis: usize,
        /// Reference − measured [rad].
        error_rad: f64,
        /// The bound [rad].
        bound_rad: f64,
    },
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Fault::NonFiniteOutput { nn_step, channel } => write!(
                f,
                "NN step {nn_step}: the network output is not finite (channel {channel}); braking to a stop"
            ),
            Fault::NonFiniteInput { nn_step } => write!(
                f,
                "NN step {nn_step}: the network input is not finite; braking to a stop"
            ),
            Fault::UpperLayer { nn_step } => {
                write!(f, "NN step {nn_step}: the upper layer failed; braking to a stop")
            }
            Fault::OutOfDistribution {
                nn_step,
                channel,
                sigma,
            } => write!(
                f,
                "NN step {nn_step}: network input {channel} is {sigma:.1} σ from its training mean; braking to a stop"
            ),
            Fault::JointLimit {
                nn_step,
                axis,
                theta_rad,
            } => write!(
                f,
                "NN step {nn_step}: axis {axis} at {theta_rad:.4} rad is outside its limits; braking to a stop"
            ),
            Fault::Joint {
                tick,
                arm,
                axis,
                theta_rad,
            } => write!(
                f,
                "tick {tick}: joint-limit guard: {} axis {axis} at {theta_rad:.4} rad is outside its limits; braking to a stop",
                arm_name(*arm)

            ),
            Fault::Velocity {
                tick,
                arm,
                axis,
                omega_rad_s,
                limit_rad_s,
            } => write!(
                f,
                "tick {tick}: velocity guard: {} axis {axis} at {omega_rad_s:.2} rad/s is beyond its {limit_rad_s} rad/s; braking to a stop",
                arm_name(*arm)

            ),
            Fault::Saturation {
                tick,
                arm,
                axis,
                secs,
                window_secs,
                tau_nm,
            } => write!(
                f,
                "tick {tick}: saturation guard: {} axis {axis} at its torque limit ({tau_nm:.2} N·m) for more than {secs} s of the last {window_secs} s; braking to a stop",
                arm_name(*arm)

            ),
            Fault::Tracking {
                tick,
                arm,
                axis,
                error_rad,
                bound_rad,
            } => write!(
                f,
                "tick {tick}: tracking guard: {} axis {axis} is {error_rad:.4} rad from its reference (bound ±{bound_rad} rad); braking to a stop",
                arm_name(*arm)

            ),
        }
    }
}

/// "the follower's" or "the leader's".
fn arm_name(arm: usize) -> &'static str {
    match arm {
        crate::control_loop::LEADER => "the leader's",
        _ => "the follower's",
    }
}

/// The lower layer, its PID and the held command of one arm.
#[derive(Debug)]
pub struct NnRuntime {
    params: RuntimeParams,
    lower: LowerLayer,
    /// The outer loop (the paper's PID unless replaced); `None`: the network alone.
    outer: Option<Box<dyn OuterLoop>>,
    n_axes: usize,
    chunk_theta: Vec<f64>,
    chunk_omega: Vec<f64>,
    chunk_k0: u64,
    target_theta: Vec<f64>,
    target_omega: Vec<f64>,
    next_theta: Vec<f64>,
    next_omega: Vec<f64>,
    pred: Vec<f64>,
    measured: Vec<f64>,
    u: Vec<f64>,
    u_dot: Vec<f64>,
    upper_theta: Vec<f64>,
    upper_omega: Vec<f64>,
    x: Vec<f32>,
    y: Vec<f32>,
    cmd_theta: Vec<f64>,
    cmd_omega: Vec<f64>,
    cmd_tau: Vec<f64>,
    ood: OodGuard,
    fault: Option<Fault>,
}

impl NnRuntime {
    /// Builds the runtime for an arm of `n_axes` axes.
    pub fn new(params: RuntimeParams, lower: LowerLayer, n_axes: usize) -> Result<Self> {
        let d = params.learned_axes.len();
        let meta = &lower.weights().meta;
        if meta.input_dim() != 5 * d || meta.output_dim() != 6 * d {
            return Err(CoreError::Shape {
                what: "network input width (5 × learned DOF)",
                expected: 5 * d,
                got: meta.input_dim(),
            });
        }
        for (what, len) in [
            ("joint_limits_rad", params.joint_limits_rad.len()),
            ("limit_margins", params.limit_margins.len()),
        ] {
            if len != n_axes {
                return Err(CoreError::Shape {
                    what,
                    expected: n_axes,
                    got: len,
                });
            }
        }
        if let Some(&a) = params.learned_axes.iter().find(|&&a| a >= n_axes) {
            return Err(CoreError::Shape {
                what: "learned axis index",
                expected: n_axes,
                got: a,
            });
        }
        params.validate()?;
        let outer = match params.pid {
            Some(g) => Some(Box::new(NnPid::new(
                d,
                g,
                params.nn_period_secs,
                params.derivative_cutoff_hz,
                params.discretization,
            )?) as Box<dyn OuterLoop>),
            None => None,
        };
        let s = params.chunk_steps;
        let w = lower.weights();
        let ood = OodGuard::new(params.ood, &w.norm, &w.meta.channels.held_inputs);
        Ok(Self {
            ood,
            outer,
            lower,
            n_axes,
            chunk_theta: vec![0.0; s * n_axes],
            chunk_omega: vec![0.0; s * n_axes],
            chunk_k0: 0,
            target_theta: vec![0.0; d],
            target_omega: vec![0.0; d],
            next_theta: vec![0.0; d],
            next_omega: vec![0.0; d],
            pred: vec![0.0; 3 * d],
            measured: vec![0.0; 2 * d],
            u: vec![0.0; d],
            u_dot: vec![0.0; d],
            upper_theta: vec![0.0; d],
            upper_omega: vec![0.0; d],
            x: vec![0.0; 5 * d],
            y: vec![0.0; 6 * d],
            cmd_theta: vec![0.0; n_axes],
            cmd_omega: vec![0.0; n_axes],
            cmd_tau: vec![0.0; n_axes],
            fault: None,
            params,
        })
    }

    /// Runs NN step `k` on this tick's arm state (all axes); updates the held command.
    /// Faults are latched, not returned: see [`NnRuntime::fault`].
    ///
    /// The phases: joint limits → the upper layer's chunk and the PID's targets → the PID's
    /// correction → the network's input → the guard and the network → the command. The same
    /// as [`NnRuntime::begin_step`], this runtime's own network, [`NnRuntime::finish_step`].
    pub fn nn_step(
        &mut self,
        k: u64,
        state: ArmState<'_>,
        upper: &mut dyn UpperLayer,
    ) -> Result<()> {
        if self.begin_step(k, state, upper)? {
            self.run_network(k, state);
        }
        Ok(())
    }

    /// The second half of a step begun by [`NnRuntime::begin_step`], on this runtime's own
    /// network.
    pub fn run_network(&mut self, k: u64, state: ArmState<'_>) {
        let ok = self.lower.step(&self.x, &mut self.y).is_ok();
        self.end_step(k, state, ok);
    }

    /// The first half of NN step `k`, up to the network's input ([`NnRuntime::network_input`]):
    /// `true` when the network is to run on it, `false` when the step is over (a latched
    /// fault, or one found now). Lets a caller run many runtimes' networks as one batch.
    pub fn begin_step(
        &mut self,
        k: u64,
        state: ArmState<'_>,
        upper: &mut dyn UpperLayer,
    ) -> Result<bool> {
        if state.theta_rad.len() != self.n_axes || upper.n_dof() != self.n_axes {
            return Err(CoreError::Shape {
                what: "arm state / upper-layer axes",
                expected: self.n_axes,
                got: state.theta_rad.len().min(upper.n_dof()),
            });
        }
        if self.fault.is_some() {
            self.ood.clear_entered(); // no check this step: nothing newly out
            return Ok(false);
        }
        let fault = self
            .limit_fault(k, state)
            .or_else(|| self.advance_upper(k, state, upper));
        if let Some(f) = fault {
            self.trip(f, state);
            return Ok(false);
        }
        self.pid_correction(state)?;
        self.fill_input(state);
        if let Some(f) = self.guard(k) {
            self.trip(f, state);
            return Ok(false);
        }
        Ok(true)
    }

    /// The network's input of the step begun (physical units, `5 × learned DOF`).
    pub fn network_input(&self) -> &[f32] {
        &self.x
    }

    /// The second half of NN step `k`, on the network's output `y` for
    /// [`NnRuntime::network_input`] (`6 × learned DOF`), or `None` when the network refused
    /// that input (non-finite): the command, or the fault.
    pub fn finish_step(&mut self, k: u64, state: ArmState<'_>, y: Option<&[f32]>) -> Result<()> {
        if let Some(y) = y {
            if y.len() != self.y.len() {
                return Err(CoreError::Shape {
                    what: "network output",
                    expected: self.y.len(),
                    got: y.len(),
                });
            }
            self.y.copy_from_slice(y);
        }
        self.end_step(k, state, y.is_some());
        Ok(())
    }

    /// The output checked, then the command (or the fault).
    fn end_step(&mut self, k: u64, state: ArmState<'_>, forward_ok: bool) {
        let fault = match self.y.iter().position(|v| !v.is_finite()) {
            _ if !forward_ok => Some(Fault::NonFiniteInput { nn_step: k }),
            Some(channel) => Some(Fault::NonFiniteOutput {
                nn_step: k,
                channel,
            }),
            None => None,
        };
        match fault {
            Some(f) => self.trip(f, state),
            None => self.write_command(),
        }
    }

    /// The first axis outside its URDF limits, as a fault.
    fn limit_fault(&self, k: u64, state: ArmState<'_>) -> Option<Fault> {
        let (axis, (&theta_rad, _)) = state
            .theta_rad
            .iter()
            .zip(&self.params.joint_limits_rad)
            .enumerate()
            .find(|(_, (t, &(lo, hi)))| !(lo..=hi).contains(*t))?;
        Some(Fault::JointLimit {
            nn_step: k,
            axis,
            theta_rad,
        })
    }

    /// A new chunk when due; the PID's target (the point k, from the last step) and the next
    /// point k+1 of the chunk. At k = 0 the target and prediction are the measured state.
    fn advance_upper(
        &mut self,
        k: u64,
        state: ArmState<'_>,
        upper: &mut dyn UpperLayer,
    ) -> Option<Fault> {
        let s = self.params.chunk_steps as u64;
        let refresh = k == 0 || self.params.hold == UpperHold::Sliding || k % s == 0;
        if refresh {
            if upper
                .chunk(k, &mut self.chunk_theta, &mut self.chunk_omega)
                .is_err()
            {
                return Some(Fault::UpperLayer { nn_step: k });
            }
            self.chunk_k0 = k;
        }
        let next = (k - self.chunk_k0).min(s - 1) as usize * self.n_axes; // the point k+1
        let learned = &self.params.learned_axes;
        for (j, &a) in learned.iter().enumerate() {
            if k == 0 {
                self.target_theta[j] = state.theta_rad[a];
                self.target_omega[j] = state.omega_rad_s[a];
                self.pred[j] = state.theta_rad[a];
                self.pred[learned.len() + j] = state.omega_rad_s[a];
            } else {
                self.target_theta[j] = self.next_theta[j];
                self.target_omega[j] = self.next_omega[j];
            }
            self.next_theta[j] = self.chunk_theta[next + a];
            self.next_omega[j] = self.chunk_omega[next + a];
        }
        None
    }

    /// Eq. 1: the PID's `(u, u̇)` from the target and the network's last prediction, or the
    /// measured state ([`PidFeedback`]); zero without a PID.
    fn pid_correction(&mut self, state: ArmState<'_>) -> Result<()> {
        let d = self.params.learned_axes.len();
        let feedback = match self.params.pid_feedback {
            PidFeedback::Prediction => &self.pred[..2 * d],
            PidFeedback::Measured => {
                for (j, &a) in self.params.learned_axes.iter().enumerate() {
                    self.measured[j] = state.theta_rad[a];
                    self.measured[d + j] = state.omega_rad_s[a];
                }
                &self.measured[..]
            }
        };
        match self.outer.as_mut() {
            Some(outer) => {
                let (pt, pw) = feedback.split_at(d);
                outer.step(&self.target_theta, pt, &self.target_omega, pw)?;
                self.u.copy_from_slice(outer.u());
                self.u_dot.copy_from_slice(outer.u_dot());
            }
            None => {
                self.u.fill(0.0);
                self.u_dot.fill(0.0);
            }
        }
        Ok(())
    }

    /// The network's input: the state, then the chunk's end corrected by the PID.
    fn fill_input(&mut self, state: ArmState<'_>) {
        let end = (self.params.chunk_steps - 1) * self.n_axes;
        let learned = &self.params.learned_axes;
        let d = learned.len();
        for (j, &a) in learned.iter().enumerate() {
            self.upper_theta[j] = self.chunk_theta[end + a] + self.u[j];
            self.upper_omega[j] = self.chunk_omega[end + a] + self.u_dot[j];
            self.x[j] = state.theta_rad[a] as f32;
            self.x[d + j] = state.omega_rad_s[a] as f32;
            self.x[2 * d + j] = state.tau_res_nm[a] as f32;
            self.x[3 * d + j] = self.upper_theta[j] as f32;
            self.x[4 * d + j] = self.upper_omega[j] as f32;
        }
    }

    /// The out-of-distribution guard on the input: a fault when it is asked to fault.
    fn guard(&mut self, k: u64) -> Option<Fault> {
        let (channel, sigma) = self.ood.check(&self.x)?;
        self.params.ood.fault.then_some(Fault::OutOfDistribution {
            nn_step: k,
            channel,
            sigma,
        })
    }

    /// The prediction kept for the next PID step and the command held until the next NN step
    /// (the angle kept its axis's `limit_margins` inside the joint limits).
    fn write_command(&mut self) {
        let learned = &self.params.learned_axes;
        let d = learned.len();
        for (j, &a) in learned.iter().enumerate() {
            for b in 0..3 {
                self.pred[b * d + j] = f64::from(self.y[b * d + j]);
            }
            let (lo, hi) = self.params.joint_limits_rad[a];
            let m = self.params.limit_margins[a]; // its length checked at construction
            self.cmd_theta[a] = f64::from(self.y[3 * d + j]).clamp(lo + m, (hi - m).max(lo + m));
            self.cmd_omega[a] = f64::from(self.y[4 * d + j]);
            self.cmd_tau[a] = f64::from(self.y[5 * d + j]);
        }
    }

    /// Latches `fault` and switches the command to the brake (faults are state, not errors).
    fn trip(&mut self, fault: Fault, state: ArmState<'_>) {
        self.fault = Some(fault);
        self.cmd_theta.copy_from_slice(state.theta_rad);
        self.cmd_omega.fill(0.0);
        self.cmd_tau.fill(0.0);
    }

    /// The command held until the next NN step (all axes; the locked axis is ignored by the law).
    pub fn command(&self) -> Reference<'_> {
        Reference {
            theta_rad: &self.cmd_theta,
            omega_rad_s: &self.cmd_omega,
            tau_nm: &self.cmd_tau,
        }
    }

    /// The latched fault, if any.
    pub fn fault(&self) -> Option<Fault> {
        self.fault
    }

    /// This step's PID target `θ^u_k, θ̇^u_k` (learned DOF).
    pub fn target(&self) -> (&[f64], &[f64]) {
        (&self.target_theta, &self.target_omega)
    }

    /// The upper-layer input given to the network, PID correction included.
    pub fn upper_input(&self) -> (&[f64], &[f64]) {
        (&self.upper_theta, &self.upper_omega)
    }

    /// The network's predicted next state `θ̂, θ̂̇, τ̂` (learned DOF, concatenated).
    pub fn prediction(&self) -> &[f64] {
        &self.pred
    }

    /// The PID's `u`, `u̇` of this step.
    pub fn pid_output(&self) -> (&[f64], &[f64]) {
        (&self.u, &self.u_dot)
    }

    /// The out-of-distribution guard (what the last step saw, counts so far).
    pub fn ood(&self) -> &OodGuard {
        &self.ood
    }

    /// The network.
    pub fn lower(&self) -> &LowerLayer {
        &self.lower
    }

    /// Settings in use.
    pub fn params(&self) -> &RuntimeParams {
        &self.params
    }

    /// Replaces the outer loop (the settings' PID) with `outer`, or with none; refused unless
    /// its correction has one value per learned axis. Not real-time: call it before a run.
    pub fn set_outer_loop(&mut self, outer: Option<Box<dyn OuterLoop>>) -> Result<()> {
        let d = self.params.learned_axes.len();
        if let Some(o) = &outer {
            if o.u().len() != d || o.u_dot().len() != d {
                return Err(CoreError::Shape {
                    what: "outer loop correction (one per learned axis)",
                    expected: d,
                    got: o.u().len(),
                });
            }
        }
        self.outer = outer;
        Ok(())
    }

    /// Back to the start: clears the network state, the PID and the fault.
    pub fn reset(&mut self) {
        self.lower.reset();
        if let Some(o) = self.outer.as_mut() {
            o.reset();
        }
        self.fault = None;
        self.ood.reset();
        self.cmd_theta.fill(0.0);
        self.cmd_omega.fill(0.0);
        self.cmd_tau.fill(0.0);
    }
}

#[cfg(test)]
mod tests;
