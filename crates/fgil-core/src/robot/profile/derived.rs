//! What the runtime reads off a profile: per-axis vectors in axis order, the axis sets by
//! role, the torque limits, and the robot model of its URDF.

use super::{AxisProfile, AxisRole, Profile};
use crate::error::Result;
use crate::robot::servo_model::{CURRENT_LSB_A, PULSES_PER_REV};
use crate::robot::Robot;

impl Profile {
    /// Number of controlled axes.
    pub fn n_axes(&self) -> usize {
        self.axes.len()
    }

    /// The axes' URDF joint names, in order.
    pub fn joint_names(&self) -> Vec<&str> {
        self.axes.iter().map(|a| a.joint.as_str()).collect()
    }

    /// One value per axis.
    pub fn per_axis(&self, f: impl Fn(&AxisProfile) -> f64) -> Vec<f64> {
        self.axes.iter().map(f).collect()
    }

    /// The axes of `role`, in order.
    pub fn axes_with(&self, role: AxisRole) -> Vec<usize> {
        (0..self.axes.len())
            .filter(|&i| self.axes[i].role == role)
            .collect()
    }

    /// The axes the network sees: all but the locked ones.
    pub fn learned_axes(&self) -> Vec<usize> {
        (0..self.axes.len())
            .filter(|&i| self.axes[i].role != AxisRole::Locked)
            .collect()
    }

    /// The axes that place the nib (role "arm").
    pub fn nib_axes(&self) -> Vec<usize> {
        self.axes_with(AxisRole::Arm)
    }

    /// The locked axes with their angles [rad].
    pub fn locked(&self) -> Vec<(usize, f64)> {
        self.axes_with(AxisRole::Locked)
            .into_iter()
            .map(|i| (i, self.axes[i].locked_angle_rad.unwrap_or(0.0)))
            .collect()
    }

    /// The gripper's axis (validation makes it exactly one).
    pub fn gripper_axis(&self) -> usize {
        self.axes_with(AxisRole::Gripper)
            .first()
            .copied()
            .unwrap_or(0)
    }

    /// The gripper's position that holds the pen [rad, or m for a prismatic gripper].
    pub fn grip_position(&self) -> f64 {
        self.axes[self.gripper_axis()].seed_rad()
    }

    /// The start-pose IK's seed [rad].
    pub fn ik_seed_rad(&self) -> Vec<f64> {
        self.per_axis(AxisProfile::seed_rad)
    }

    /// The park pose [rad].
    pub fn park_rad(&self) -> Vec<f64> {
        self.per_axis(AxisProfile::park_pose_rad)
    }

    /// The controller's torque limit of each axis [N·m, or N on a linkage]: its goal-current
    /// clamp times its model's torque constant times [`Profile::torque_constant_scale`],
    /// through the linkage of a prismatic axis.
    pub fn torque_limits_nm(&self) -> Vec<f64> {
        self.per_axis(|a| {
            f64::from(a.servo.goal_current_clamp_raw)
                * CURRENT_LSB_A
                * self.torque_constant_nm_per_a(a)
                / a.servo.joint_per_servo_rad()
        })
    }

    /// How far inside its joint limits each axis's network command stays [rad, or m on a
    /// linkage]: [`Profile::command_limit_margin_rad`] of the servo, through the linkage (a
    /// margin of 0.02 m on a gripper that opens 0.029 m would leave it no range).
    pub fn command_limit_margins(&self) -> Vec<f64> {
        self.per_axis(|a| self.command_limit_margin_rad * a.servo.joint_per_servo_rad())
    }

    /// One encoder pulse of each axis [rad, or m on a linkage].
    pub fn encoder_resolution(&self) -> Vec<f64> {
        let rad_per_pulse = std::f64::consts::TAU / f64::from(PULSES_PER_REV);
        self.per_axis(|a| rad_per_pulse * a.servo.joint_per_servo_rad())
    }

    /// Torque per ampere of an axis's servo as the controller uses it [N·m/A].
    pub fn torque_constant_nm_per_a(&self, axis: &AxisProfile) -> f64 {
        axis.servo.model.torque_constant_nm_per_a() * self.torque_constant_scale
    }

    /// The rigid-body model of the URDF with the tool point at the nib, its joints checked to
    /// be the profile's axes in order (parsed once per profile name and process, then cloned:
    /// batched rollouts build many).
    pub fn robot(&self) -> Result<Robot> {
        use std::collections::HashMap;
        use std::hash::{DefaultHasher, Hash, Hasher};
        use std::sync::{Mutex, OnceLock};
        static PARSED: OnceLock<Mutex<HashMap<(u64, usize), Robot>>> = OnceLock::new();
        let cache = PARSED.get_or_init(|| Mutex::new(HashMap::new()));
        let mut h = DefaultHasher::new();
        (&self.urdf_text, &self.tool_link, self.joint_names()).hash(&mut h);
        let key = (h.finish(), self.urdf_text.len());
        if let Some(r) = cache.lock().ok().and_then(|c| c.get(&key).cloned()) {
            return Ok(r);
        }
        let robot = Robot::from_urdf_str(&self.urdf_text, &self.tool_link)?;
        robot.require_joints(&self.joint_names())?;
        if let Ok(mut c) = cache.lock() {
            c.insert(key, robot.clone());
        }
        Ok(robot)
    }
}
