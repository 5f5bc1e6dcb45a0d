//! Robot model from URDF: forward kinematics to a tool point, geometric Jacobian, RNEA.
//!
//! The model is a kinematic tree of every URDF link (fixed joints included), in depth-first
//! order from the root. Its generalized coordinates are the *actuated* joints: revolute and
//! prismatic joints that are not `<mimic>`s, in that same order. A mimic joint follows its
//! source, `q_m = multiplier·q_s + offset`, and its torque is added to the source's.

mod dynamics;
mod frames;
pub mod ik;
mod load;
pub mod pen_urdf;
pub mod profile;
pub mod servo_model;
mod urdf_checks;

pub use dynamics::Workspace;
pub use frames::LinkFrame;
pub use profile::{AxisRole, PenHold, Profile, DEFAULT_ROBOT};

use nalgebra::{Isometry3, Matrix3, Vector3};

/// Standard gravity [m/s²], along −z of the root frame.
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// How a body moves relative to its parent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Motion {
    /// Rigidly attached (URDF `fixed`).
    Fixed,
    /// Rotation about `axis` (unit, joint frame) by the coordinate.
    Revolute,
    /// Translation along `axis` by the coordinate.
    Prismatic,
}

impl Motion {
    /// `joint_from_body`: the joint's motion at its coordinate `qi`, about or along its unit
    /// `axis`.
    pub(crate) fn at(self, axis: &Vector3<f64>, qi: f64) -> Isometry3<f64> {
        use nalgebra::{Translation3, Unit, UnitQuaternion};
        match self {
            Motion::Fixed => Isometry3::identity(),
            Motion::Revolute => Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&Unit::new_unchecked(*axis), qi),
            ),
            Motion::Prismatic => {
                Isometry3::from_parts(Translation3::from(axis * qi), UnitQuaternion::identity())
            }
        }
    }
}

/// Which coordinate drives a body's joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Drive {
    pub dof: usize,
    pub multiplier: f64,
    pub offset: f64,
}

#[derive(Debug, Clone)]
pub(crate) struct Body {
    pub link_name: String,
    pub parent: Option<usize>,
    pub parent_from_joint: Isometry3<f64>,
    pub axis: Vector3<f64>,
    pub motion: Motion,
    pub drive: Option<Drive>,
    pub mass_kg: f64,
    pub com_in_body: Vector3<f64>,
    pub inertia_in_body: Matrix3<f64>,
}

/// One actuated joint: a generalized coordinate of the model.
#[derive(Debug, Clone, PartialEq)]
pub struct JointInfo {
    /// URDF joint name.
    pub name: String,
    /// Lower position limit [rad or m].
    pub lower: f64,
    /// Upper position limit [rad or m].
    pub upper: f64,
    /// Effort limit [N·m or N].
    pub effort: f64,
    /// Velocity limit [rad/s or m/s].
    pub velocity: f64,
    /// URDF `<dynamics damping>` [N·m·s/rad].
    pub damping: f64,
    /// URDF `<dynamics friction>` [N·m].
    pub friction: f64,
    /// A prismatic joint (its coordinate in m, its effort in N), else revolute.
    pub prismatic: bool,
}

/// A rigid-body model of a robot with a tool point.
#[derive(Debug, Clone)]
pub struct Robot {
    name: String,
    bodies: Vec<Body>,
    joints: Vec<JointInfo>,
    tool_body: usize,
    gravity: Vector3<f64>,
}

impl Robot {
    /// Robot name from the URDF.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of generalized coordinates (actuated joints).
    pub fn n_dof(&self) -> usize {
        self.joints.len()
    }

    /// The actuated joints, in coordinate order.
    pub fn joints(&self) -> &[JointInfo] {
        &self.joints
    }

    /// Name of the link used as the tool point.
    pub fn tool_link(&self) -> &str {
        &self.bodies[self.tool_body].link_name
    }

    /// Total mass of the model [kg].
    pub fn total_mass_kg(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass_kg).sum()
    }

    /// Gravity vector in the root frame [m/s²] (default `(0, 0, −9.80665)`).
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }
}

#[cfg(test)]
mod tests;
