//! The simulated follower as a [`Plant`] of fgil-core's control loop: encoders and torques of
//! the rapier arm, and per period the nib's contact with the board and one physics step.

use crate::board::BoardParams;
use crate::error::SimError;
use crate::operator::{hand_wrench, tremor, OperatorParams, Target, Variation};
use crate::plant::ArmBodies;
use crate::scene::{board_to_world, nib_step, pen_down, Nib};
use fgil_core::control_loop::{Plant, Tick};
use fgil_core::robot::CRANE_X7_TOOL_LINK;
use rapier3d_f64::prelude::PhysicsWorld;

/// One simulated arm holding the pen over the board.
pub struct SimArmPlant {
    pub(crate) world: PhysicsWorld,
    pub(crate) bodies: ArmBodies,
    pub(crate) board: BoardParams,
    /// The nib of the last period (pose, velocity, contact): the simulator's ground truth.
    pub(crate) nib: Option<Nib>,
    /// The simulated operator's hand on this arm (direct teaching), if any.
    pub(crate) hand: Option<Hand>,
}

/// The operator's hand guiding the arm by its pen: a Cartesian impedance towards the plan's
/// target of each tick (with tremor), pen axis held down.
pub(crate) struct Hand {
    pub(crate) operator: OperatorParams,
    pub(crate) variation: Variation,
    /// One target per tick.
    pub(crate) targets: Vec<Target>,
}

impl SimArmPlant {
    /// The arm `bodies` in `world` over `board`.
    pub(crate) fn new(world: PhysicsWorld, bodies: ArmBodies, board: BoardParams) -> Self {
        Self {
            world,
            bodies,
            board,
            nib: None,
            hand: None,
        }
    }

    /// Applies the hand's wrench of tick `k` at the pen (after the nib's force, as the trial
    /// loop always did).
    fn apply_hand(&mut self, h: &Hand, k: usize, t_secs: f64) -> Result<(), SimError> {
        let target = h
            .targets
            .get(k)
            .ok_or_else(|| SimError::Config(format!("no operator target for tick {k}")))?;
        let tr = tremor(&h.operator, &h.variation, t_secs);
        let p_star = board_to_world(
            &self.board,
            [
                target.uvz_m[0] + tr[0],
                target.uvz_m[1] + tr[1],
                target.uvz_m[2],
            ],
        );
        let b = &self.bodies;
        let hp = b.link_pose(&self.world, CRANE_X7_TOOL_LINK)?;
        let hv = b.point_velocity(&self.world, CRANE_X7_TOOL_LINK, &hp.translation.vector);
        let hw = b.link_angvel(&self.world, CRANE_X7_TOOL_LINK);
        let rot = hp.rotation.to_rotation_matrix();
        let (f, m) = hand_wrench(
            &h.operator,
            &p_star,
            &hp.translation.vector,
            &hv,
            &pen_down(),
            &rot,
            &hw,
        );
        b.add_force_at(
            &mut self.world,
            CRANE_X7_TOOL_LINK,
            &f,
            &hp.translation.vector,
        );
        b.add_torque_on(&mut self.world, CRANE_X7_TOOL_LINK, &m);
        Ok(())
    }
}

impl Plant for SimArmPlant {
    type Error = SimError;

    fn read(&mut self, _tick: Tick, theta_rad: &mut [f64]) -> Result<(), SimError> {
        self.bodies.encoder_angles(&self.world, theta_rad)
    }

    fn write(&mut self, _tick: Tick, tau_ref_nm: &[f64]) -> Result<(), SimError> {
        self.bodies.write_torques(tau_ref_nm)?;
        self.bodies.apply(&mut self.world);
        Ok(())
    }

    fn advance(&mut self, tick: Tick) -> Result<(), SimError> {
        // The contact from the pose before the step, its force applied during it.
        self.nib = Some(nib_step(&mut self.world, &self.bodies, &self.board)?);
        if let Some(h) = self.hand.take() {
            let applied = self.apply_hand(&h, tick.k as usize, tick.t_secs);
            self.hand = Some(h);
            applied?;
        }
        self.world.step();
        Ok(())
    }
}
