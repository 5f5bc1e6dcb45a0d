//! The simulated follower as a [`Plant`] of fgil-core's control loop: encoders and torques of
//! the rapier arm, and per period the nib's contact with the board and one physics step.

use crate::board::BoardParams;
use crate::error::SimError;
use crate::frames::{board_to_world, pen_down};
use crate::nib::{nib_step, Nib};
use crate::operator::{hand_wrench, tremor, OperatorParams, Target, Variation};
use crate::plant::ArmBodies;
use fgil_core::control_loop::{Plant, Tick, FOLLOWER};
use rapier3d_f64::prelude::PhysicsWorld;

/// The simulated follower holding the pen over the board (and, in teleoperation, the leader,
/// in the same world).
pub struct SimArmPlant {
    pub(crate) world: PhysicsWorld,
    /// Arm bodies by `FOLLOWER` / `LEADER` index.
    pub(crate) arms: Vec<ArmBodies>,
    pub(crate) board: BoardParams,
    /// The nib of the last period (pose, velocity, contact): the simulator's ground truth.
    pub(crate) nib: Option<Nib>,
    /// The simulated operator's hand, if any: on the follower (direct teaching) or on the
    /// leader (teleoperation).
    pub(crate) hand: Option<Hand>,
    /// Whether the hand holds its arm now ([`Self::set_hand_on`]).
    hand_on: bool,
    /// Whether the first arm's nib meets the board (not for a leader alone in its world: it
    /// writes in the air, as in the teleoperation of [`crate::scene::run_trial`]).
    pub(crate) board_contact: bool,
}

/// The operator's hand guiding the arm by its pen: a Cartesian impedance towards the plan's
/// target of each tick (with tremor), pen axis held down.
pub(crate) struct Hand {
    pub(crate) operator: OperatorParams,
    pub(crate) variation: Variation,
    /// One target per tick.
    pub(crate) targets: Vec<Target>,
    /// The arm it holds (`FOLLOWER` or `LEADER`).
    pub(crate) arm: usize,
    /// What of the pen's orientation it holds (the arm's profile says).
    pub(crate) pen_hold: fgil_core::robot::PenHold,
}

impl SimArmPlant {
    /// The arms (follower first) in `world` over `board`.
    pub(crate) fn new(world: PhysicsWorld, arms: Vec<ArmBodies>, board: BoardParams) -> Self {
        Self {
            world,
            arms,
            board,
            nib: None,
            hand: None,
            hand_on: true,
            board_contact: true,
        }
    }

    /// The nib of the last period (an error before the first `advance`).
    pub(crate) fn nib(&self) -> Result<&Nib, SimError> {
        self.nib
            .as_ref()
            .ok_or_else(|| SimError::Config("the plant has not advanced".into()))
    }

    /// The follower's true (not quantized) angles and velocities: the simulator's ground truth,
    /// what a servo's own sensors would see.
    pub fn true_state(
        &self,
        theta_rad: &mut [f64],
        omega_rad_s: &mut [f64],
    ) -> Result<(), SimError> {
        let a = self.arm(FOLLOWER)?;
        a.true_angles(&self.world, theta_rad)?;
        a.true_velocities(&self.world, omega_rad_s)
    }

    /// The follower's torques applied at the last step, after saturation [N·m].
    pub fn applied_torques(&self) -> &[f64] {
        self.arms[FOLLOWER].applied_torques()
    }

    /// The nib's height above the board's surface at the last step [m] (below 0: pressed
    /// into it); `None` before the first step.
    pub fn nib_above_board_m(&self) -> Option<f64> {
        let nib = self.nib.as_ref()?;
        Some(nib.p.z - self.board.surface_z_m())
    }

    /// Where the nib laid ink at the last step, board (u, v) [m]; `None` when it did not.
    pub fn ink_uv(&self) -> Option<[f64; 2]> {
        self.ink_world_m()
            .map(|p| crate::frames::world_to_board(&self.board, &p))
    }

    /// Where the nib laid ink at the last step, world frame [m]; `None` when it did not.
    pub fn ink_world_m(&self) -> Option<nalgebra::Vector3<f64>> {
        let nib = self.nib.as_ref()?;
        nib.contact.inking.then_some(nib.contact.point_world_m)
    }

    /// The operator's hand takes (`true`, the default) or lets go of its arm: an emulated
    /// leader's operator holds it while the host's run drives the servos' current, and lets
    /// go when the run ends (the stop lifts the arm, as on a real leader).
    pub fn set_hand_on(&mut self, on: bool) {
        self.hand_on = on;
    }

    /// The board the nib writes on.
    pub fn board(&self) -> &BoardParams {
        &self.board
    }

    /// The bodies of `arm`.
    pub(crate) fn arm(&self, arm: usize) -> Result<&ArmBodies, SimError> {
        self.arms.get(arm).ok_or_else(|| no_arm(arm))
    }

    /// Applies the hand's wrench of tick `k` at the pen (after the nib's force, as the trial
    /// loop always did); past its plan the hand holds the plan's last target (a session on
    /// the emulated bus may outlast the plan).
    fn apply_hand(&mut self, h: &Hand, k: usize, t_secs: f64) -> Result<(), SimError> {
        let last = h.targets.len().saturating_sub(1);
        let target = h
            .targets
            .get(k.min(last))
            .ok_or_else(|| SimError::Config("the operator has no plan".into()))?;
        let tr = tremor(&h.operator, &h.variation, t_secs);
        let p_star = board_to_world(
            &self.board,
            [
                target.uvz_m[0] + tr[0],
                target.uvz_m[1] + tr[1],
                target.uvz_m[2],
            ],
        );
        let b = self.arms.get(h.arm).ok_or_else(|| no_arm(h.arm))?;
        let tool = b.tool_link();
        let hp = b.link_pose(&self.world, tool)?;
        let hv = b.point_velocity(&self.world, tool, &hp.translation.vector);
        let hw = b.link_angvel(&self.world, tool);
        let rot = hp.rotation.to_rotation_matrix();
        let (f, m) = hand_wrench(
            &h.operator,
            (&p_star, &hp.translation.vector, &hv),
            (&pen_down(), &rot, &hw),
            h.pen_hold,
        );
        b.add_force_at(&mut self.world, tool, &f, &hp.translation.vector);
        b.add_torque_on(&mut self.world, tool, &m);
        Ok(())
    }
}

impl Plant for SimArmPlant {
    type Error = SimError;

    fn read(&mut self, arm: usize, _tick: Tick, theta_rad: &mut [f64]) -> Result<(), SimError> {
        self.arm(arm)?.encoder_angles(&self.world, theta_rad)
    }

    fn write(&mut self, arm: usize, _tick: Tick, tau_ref_nm: &[f64]) -> Result<(), SimError> {
        let bodies = self.arms.get_mut(arm).ok_or_else(|| no_arm(arm))?;
        bodies.write_torques(tau_ref_nm)?;
        bodies.apply(&mut self.world);
        Ok(())
    }

    fn advance(&mut self, tick: Tick) -> Result<(), SimError> {
        // The contact from the pose before the step, its force applied during it.
        if self.board_contact {
            self.nib = Some(nib_step(
                &mut self.world,
                &self.arms[FOLLOWER],
                &self.board,
            )?);
        }
        if let Some(h) = self.hand.take() {
            let applied = match self.hand_on {
                true => self.apply_hand(&h, tick.k as usize, tick.t_secs),
                false => Ok(()),
            };
            self.hand = Some(h);
            applied?;
        }
        self.world.step();
        Ok(())
    }
}

fn no_arm(arm: usize) -> SimError {
    SimError::Config(format!("the simulated plant has no arm {arm}"))
}
