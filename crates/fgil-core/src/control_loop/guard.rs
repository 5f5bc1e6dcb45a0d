//! The loop's guard: a [`Supervisor`] on every arm, and after its first fault the brake, which
//! holds the angles measured at the fault whatever the drive was, until the loop ends the run:
//! the PD of the position law with the robot model's gravity in place of the disturbance
//! observer's estimate, `τ = J_n (Kp (θ_fault − θ) − Kd θ̇) + g(θ)`. Not the DOB: with the arm's
//! inertia well above J_n, the DOB-compensated loop is what oscillates in the playback runaway
//! (docs/safety.md), and it went on oscillating through a brake that kept it (J1 0.5–0.96 rad/s
//! for the whole 0.5 s); a PD on the rigid arm is stable whatever its inertia.

use super::supervisor::{SafetyLimits, Supervisor, Tracked, Watched};
use super::{FOLLOWER, LEADER};
use crate::blocks::controller::{position_law, ArmParams, ArmState, Reference};
use crate::error::Result;
use crate::runtime::Fault;
use crate::tick::ArmObserver;

/// One arm's tick as the guard sees it: its state, its command and what it tracks.
pub(super) struct ArmTick<'a> {
    pub(super) state: ArmState<'a>,
    pub(super) tau_ref_nm: &'a [f64],
    pub(super) tau_max_nm: &'a [f64],
    pub(super) reference: Option<Tracked<'a>>,
}

/// What the supervisor of `arm` sees of tick `k`.
fn watched<'a>(k: u64, arm: usize, t: &ArmTick<'a>) -> Watched<'a> {
    Watched {
        k,
        arm,
        theta_rad: t.state.theta_rad,
        omega_rad_s: t.state.omega_rad_s,
        tau_ref_nm: t.tau_ref_nm,
        tau_max_nm: t.tau_max_nm,
        reference: t.reference,
    }
}

/// The supervisors of a loop's arms and the angles its brake holds.
#[derive(Debug, Clone)]
pub(super) struct Guard {
    follower: Supervisor,
    leader: Option<Supervisor>,
    hold_rad: Vec<f64>,
    leader_hold_rad: Vec<f64>,
    zeros: Vec<f64>,
    braking: bool,
}

impl Guard {
    /// The guard of an arm of `n` axes at `dt_secs` under `limits`.
    pub(super) fn new(limits: SafetyLimits, n: usize, dt_secs: f64) -> Result<Self> {
        Ok(Self {
            follower: Supervisor::new(limits, n, dt_secs)?,
            leader: None,
            hold_rad: vec![0.0; n],
            leader_hold_rad: vec![0.0; n],
            zeros: vec![0.0; n],
            braking: false,
        })
    }

    /// Supervises a leader arm too, under the follower's limits.
    pub(super) fn add_leader(&mut self) {
        let mut leader = self.follower.clone();
        leader.reset();
        self.leader = Some(leader);
    }

    /// A new run: no fault, no brake.
    pub(super) fn reset(&mut self) {
        self.follower.reset();
        if let Some(l) = self.leader.as_mut() {
            l.reset();
        }
        self.braking = false;
    }

    /// Braking after a fault of its own.
    pub(super) fn braking(&self) -> bool {
        self.braking
    }

    /// Checks tick `k` of the follower and the leader; the first fault starts the brake at the
    /// angles they stand at now.
    pub(super) fn check(
        &mut self,
        k: u64,
        follower: ArmTick<'_>,
        leader: Option<ArmTick<'_>>,
    ) -> Option<Fault> {
        let mut fault = self.follower.check(watched(k, FOLLOWER, &follower));
        if let (Some(s), Some(l)) = (self.leader.as_mut(), leader.as_ref()) {
            let f = s.check(watched(k, LEADER, l)); // its window moves on either way
            fault = fault.or(f);
        }
        if fault.is_some() {
            self.hold_rad.copy_from_slice(follower.state.theta_rad);
            if let Some(l) = leader.as_ref() {
                self.leader_hold_rad.copy_from_slice(l.state.theta_rad);
            }
            self.braking = true;
        }
        fault
    }

    /// The brake's command of the follower (`leader`: false) or the leader into `tau_ref_nm`,
    /// from its observer's state and gravity model.
    pub(super) fn brake(
        &self,
        leader: bool,
        params: &ArmParams,
        observer: &ArmObserver,
        tau_ref_nm: &mut [f64],
    ) {
        let measured = observer.state();
        let state = ArmState {
            tau_dis_nm: observer.gravity_nm(),
            ..measured
        };
        let hold = match leader {
            true => &self.leader_hold_rad,
            false => &self.hold_rad,
        };
        let r = Reference {
            theta_rad: hold,
            omega_rad_s: &self.zeros,
            tau_nm: &self.zeros,
        };
        position_law(params, r, state, tau_ref_nm);
    }
}
