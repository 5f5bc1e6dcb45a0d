//! What a tick's sink reads of a simulated plant beyond the loop's own record: the torques
//! an arm applied, the nib (pose, velocity, contact, ink: the simulator's ground truth) and
//! the board. The sinks are written against this, not against [`SimArmPlant`], so that any
//! plant that can observe these (another simulator, an instrumented bench) logs and scores
//! a run the same way.

use crate::board::BoardParams;
use crate::error::SimResult;
use crate::nib::Nib;
use crate::sim_plant::SimArmPlant;

/// The observations a simulated run's sinks read after each tick.
pub(crate) trait SimObservation {
    /// The torques arm `arm` applied at the last step, after saturation [N·m].
    fn applied_torques_of(&self, arm: usize) -> SimResult<&[f64]>;
    /// The nib of the last period (an error before the first step).
    fn nib_state(&self) -> SimResult<&Nib>;
    /// The board the nib writes on.
    fn writing_board(&self) -> &BoardParams;
}

impl SimObservation for SimArmPlant {
    fn applied_torques_of(&self, arm: usize) -> SimResult<&[f64]> {
        Ok(self.arm(arm)?.applied_torques())
    }

    fn nib_state(&self) -> SimResult<&Nib> {
        self.nib()
    }

    fn writing_board(&self) -> &BoardParams {
        self.board()
    }
}
