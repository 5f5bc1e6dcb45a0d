//! The simulated follower as a [`Plant`] of fgil-core's control loop: encoders and torques of
//! the rapier arm, and per period the nib's contact with the board and one physics step.

use crate::board::BoardParams;
use crate::error::SimError;
use crate::plant::ArmBodies;
use crate::scene::{nib_step, Nib};
use fgil_core::control_loop::{Plant, Tick};
use rapier3d_f64::prelude::PhysicsWorld;

/// One simulated arm holding the pen over the board.
pub struct SimArmPlant {
    pub(crate) world: PhysicsWorld,
    pub(crate) bodies: ArmBodies,
    pub(crate) board: BoardParams,
    /// The nib of the last period (pose, velocity, contact): the simulator's ground truth.
    pub(crate) nib: Option<Nib>,
}

impl SimArmPlant {
    /// The arm `bodies` in `world` over `board`.
    pub(crate) fn new(world: PhysicsWorld, bodies: ArmBodies, board: BoardParams) -> Self {
        Self {
            world,
            bodies,
            board,
            nib: None,
        }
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

    fn advance(&mut self, _tick: Tick) -> Result<(), SimError> {
        // The contact from the pose before the step, its force applied during it.
        self.nib = Some(nib_step(&mut self.world, &self.bodies, &self.board)?);
        self.world.step();
        Ok(())
    }
}
