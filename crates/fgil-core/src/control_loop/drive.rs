//! What computes the command of each tick.

use crate::blocks::controller::{ArmParams, BilateralController, HybridController};
use crate::blocks::observer::FrictionModel;
use crate::runtime::{NnRuntime, UpperLayer};

/// A per-tick reference trajectory (playback of a record).
pub trait TickReference {
    /// The reference at tick `k` into `theta_rad`, `omega_rad_s`; past the end, the last
    /// angles and zero velocity.
    fn reference(&self, k: u64, theta_rad: &mut [f64], omega_rad_s: &mut [f64]);
}

/// The mode of the loop.
pub enum Drive<'a> {
    /// The hierarchical runtime (network + PID every NN step) and the hybrid controller.
    Autonomous {
        /// The runtime.
        runtime: &'a mut NnRuntime,
        /// Its upper layer.
        upper: &'a mut dyn UpperLayer,
        /// The 4-channel hybrid controller.
        controller: &'a HybridController,
    },
    /// Bilateral teleoperation: the 4-channel law between the leader and the follower.
    Bilateral {
        /// The controller of both arms.
        controller: &'a BilateralController,
        /// An extra hold on one leader axis `(axis, angle [rad], gains)`, added after the
        /// leader's observers took its command (the operator's fingers closing its gripper:
        /// a force the observers do not see as the controller's).
        leader_hold: Option<(usize, f64, &'a ArmParams)>,
    },
    /// Direct teaching: force-free control, a few axes held by position loops.
    ForceFree {
        /// Gains of the position loops and the torque limits.
        params: &'a ArmParams,
        /// The friction model compensated on the free axes.
        friction: &'a FrictionModel,
        /// `(axis, angle [rad])` held.
        held: &'a [(usize, f64)],
    },
    /// A reference replayed through the position law, no force control.
    Playback {
        /// The trajectory.
        reference: &'a dyn TickReference,
        /// Gains of the position law.
        params: &'a ArmParams,
    },
}
