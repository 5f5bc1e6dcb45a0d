//! One or two real arms as one plant: the follower, and the leader of bilateral teleoperation
//! on its own bus (the lab's setup: one USB adapter per arm).

use crate::bus::Port;
use crate::plant::{DxlPlant, HwError};
use fgil_core::control_loop::{Plant, PlantFault, Tick, FOLLOWER, LEADER};

/// The arms the loop drives.
pub struct Arms<P: Port> {
    /// The arm that writes.
    pub follower: DxlPlant<P>,
    /// The arm the operator moves, in teleoperation.
    pub leader: Option<DxlPlant<P>>,
}

impl<P: Port> Arms<P> {
    fn arm(&mut self, arm: usize) -> Result<&mut DxlPlant<P>, HwError> {
        match (arm, self.leader.as_mut()) {
            (FOLLOWER, _) => Ok(&mut self.follower),
            (LEADER, Some(l)) => Ok(l),
            _ => Err(HwError::Setup(format!(
                "no arm {arm} (teleoperation needs --leader-port)"
            ))),
        }
    }
}

impl<P: Port> Plant for Arms<P> {
    type Error = HwError;

    fn read(&mut self, arm: usize, tick: Tick, theta_rad: &mut [f64]) -> Result<(), HwError> {
        self.arm(arm)?.read(arm, tick, theta_rad)
    }

    fn write(&mut self, arm: usize, tick: Tick, tau_ref_nm: &[f64]) -> Result<(), HwError> {
        self.arm(arm)?.write(arm, tick, tau_ref_nm)
    }

    fn advance(&mut self, _tick: Tick) -> Result<(), HwError> {
        Ok(())
    }

    fn fault(&mut self) -> Option<PlantFault> {
        self.follower
            .fault()
            .or_else(|| self.leader.as_mut().and_then(DxlPlant::fault))
    }

    fn halt(&mut self) -> Result<(), HwError> {
        let f = self.follower.halt();
        let l = self.leader.as_mut().map_or(Ok(()), DxlPlant::halt);
        f.and(l)
    }
}
