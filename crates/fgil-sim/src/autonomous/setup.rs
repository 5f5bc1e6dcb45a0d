//! The simulated follower of an autonomous run at the record's start, as varied
//! ([`RunVariation`]) and, for an emulated arm that is not the nominal one, as it truly is
//! ([`ArmTruth`]).

use super::spec::RunVariation;
use crate::arm::Arm;
use crate::board::BoardParams;
use crate::error::{SimError, SimResult};
use crate::plant::{physics_world, PlantParams};
use crate::sim_plant::SimArmPlant;
use fgil_core::robot::{crane_x7, Robot};
use fgil_core::schedule::CONTROL_PERIOD_SECS;
use fgil_core::tick::ArmObserver;
use fgil_log::record::UpperRecord;

/// The follower at `upper`'s start pose, varied, over the board at `height_m`, varied, and its
/// primed observers: what [`super::run_autonomous`] runs on (and what an emulated bus of servos puts
/// behind the bytes).
pub fn setup_plant(
    upper: &UpperRecord,
    height_m: f64,
    var: &RunVariation,
) -> SimResult<(SimArmPlant, ArmObserver)> {
    setup_plant_as(upper, height_m, var, &ArmTruth::nominal())
}

/// An arm that is not the nominal one, as a real arm is not: what calibration has to find.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmTruth {
    /// Every joint's Coulomb and viscous friction times this.
    pub friction_scale: f64,
    /// A pen this much heavier than the URDF's 20 g [kg] (its centre where the URDF has it).
    pub pen_extra_kg: f64,
}

impl ArmTruth {
    /// The nominal arm: the profile's friction, the URDF's pen.
    pub const fn nominal() -> Self {
        Self {
            friction_scale: 1.0,
            pen_extra_kg: 0.0,
        }
    }

    /// The URDF of this arm: the project's with its pen's mass (and inertia) scaled.
    pub fn urdf(&self) -> SimResult<String> {
        let friction = self.friction_scale.is_finite() && self.friction_scale > 0.0;
        let pen = self.pen_extra_kg.is_finite() && self.pen_extra_kg > -crane_x7::PEN_MASS_KG;
        if !(friction && pen) {
            return Err(SimError::Config(format!(
                "arm truth {self:?}: friction scale > 0, pen at least as heavy as nothing"
            )));
        }
        if self.pen_extra_kg == 0.0 {
            return Ok(crane_x7::PEN_URDF.to_string());
        }
        Ok(fgil_core::robot::pen_urdf::with_pen_mass(
            crane_x7::PEN_URDF,
            crane_x7::PEN_MASS_KG + self.pen_extra_kg,
        )?)
    }
}

/// [`setup_plant`] of an arm whose friction and pen are `truth`'s.
pub fn setup_plant_as(
    upper: &UpperRecord,
    height_m: f64,
    var: &RunVariation,
    truth: &ArmTruth,
) -> SimResult<(SimArmPlant, ArmObserver)> {
    let max_h = BoardParams::at_height(0.0)?.max_height_m;
    let board = BoardParams::at_height((height_m + var.board_offset_m).clamp(0.0, max_h))?;
    BoardParams::at_height(height_m)?; // the asked height itself must be valid
    let urdf = truth.urdf()?;
    let robot = Robot::from_urdf_str(&urdf, crane_x7::TOOL_LINK)?;
    let mut plant = PlantParams::crane_x7();
    plant
        .coulomb_nm
        .iter_mut()
        .for_each(|c| *c *= var.coulomb_scale * truth.friction_scale);
    plant
        .viscous_nms_per_rad
        .iter_mut()
        .for_each(|v| *v *= truth.friction_scale);
    let n = crane_x7::AXES.len();
    let q0: Vec<f64> = (0..n)
        .map(|i| upper.theta_rad[i] + var.start_offset_rad[i])
        .collect();
    let mut world = physics_world(CONTROL_PERIOD_SECS, 1);
    let arm = Arm::with_urdf(&mut world, &robot, &urdf, &plant, &q0)?;
    Ok((
        SimArmPlant::new(world, vec![arm.bodies], board),
        arm.observer,
    ))
}
