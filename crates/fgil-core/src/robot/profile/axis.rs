//! One controlled axis of a profile: its joint, its role, its gains, observer, friction and
//! limits, and the servo that drives it.

use crate::robot::servo_model::ServoModel;
use serde::Deserialize;

/// What an axis does in the paper's set-up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AxisRole {
    /// Places the nib: the network commands it, the IK solves for it.
    Arm,
    /// Held by position control at its `locked_angle_rad` (the paper's CRANE-X7 J3); the
    /// network never sees it.
    Locked,
    /// Holds the pen at its `grip_rad`; the network sees it (a held, constant channel).
    Gripper,
}

/// The servo of one axis (the hardware's map; the simulator reads its model and clamp).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoSpec {
    /// Bus ID.
    pub id: u8,
    /// Model.
    pub model: ServoModel,
    /// +1 or −1: the joint angle's sign against the servo's.
    pub direction: i8,
    /// The servo's raw position at joint angle 0 [pulse].
    pub zero_pulse: i32,
    /// Position P, I and D Gain (84, 82, 80) the arm's makers set.
    pub position_gains_pid: [u16; 3],
    /// Min and Max Position Limit (52, 48) the arm's makers set [pulse].
    pub position_limits_pulse: [i32; 2],
    /// The goal-current clamp of the controller [2.69 mA]: with the model's torque constant
    /// and the profile's `torque_constant_scale`, the axis's torque limit.
    pub goal_current_clamp_raw: u16,
    /// A prismatic axis only: the linkage from the servo's horn to the joint, metres of joint
    /// travel per radian of the servo (its magnitude; `direction` carries the sign). A
    /// revolute axis is driven directly (one radian per radian) and has none.
    pub linkage_m_per_rad: Option<f64>,
}

impl ServoSpec {
    /// Joint units (rad, or m on a linkage) per radian of the servo.
    pub fn joint_per_servo_rad(&self) -> f64 {
        self.linkage_m_per_rad.unwrap_or(1.0)
    }
}

/// One controlled axis, as a profile's `[[axes]]` entry holds it. The keys name a revolute
/// axis's units; a prismatic axis (a linear gripper) takes the same keys in its linear units
/// (kg, N·s/m, m/s; the IK and pose angles in m), as the rigid-body model does.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisProfile {
    /// The URDF joint.
    pub joint: String,
    /// Its role.
    pub role: AxisRole,
    /// The angle a locked axis is held at [rad] (locked axes only).
    pub locked_angle_rad: Option<f64>,
    /// The angle that holds the pen [rad] (a revolute gripper only).
    pub grip_rad: Option<f64>,
    /// The opening that holds the pen [m] (a prismatic gripper only).
    pub grip_m: Option<f64>,
    /// Nominal inertia J_n of the observers and the laws [kg·m²].
    pub nominal_inertia_kgm2: f64,
    /// Position gain of the 4-channel and hold laws [1/s²].
    pub kp_per_s2: f64,
    /// Velocity gain of the same laws [1/s].
    pub kd_per_s: f64,
    /// Force gain of the 4-channel law [–].
    pub kf: f64,
    /// Cutoff g of the velocity pseudo-derivative, the DOB and the RFOB [rad/s].
    pub observer_cutoff_rad_s: f64,
    /// Identified viscous friction D [N·m·s/rad].
    pub viscous_nms_per_rad: f64,
    /// The velocity guard: |θ̇| above this faults [rad/s].
    pub velocity_limit_rad_s: f64,
    /// Where the start-pose IK begins [rad] (arm axes; a locked axis: its angle, the gripper:
    /// its `grip_rad`).
    pub ik_seed_rad: Option<f64>,
    /// The rest pose of a parking stop [rad] (arm axes; as `ik_seed_rad` for the others).
    pub park_rad: Option<f64>,
    /// The servo.
    pub servo: ServoSpec,
    /// How `fgil-hw identify` swings this axis (none: held at the park pose).
    pub excitation: Option<ExcitationSpec>,
}

/// One axis's swing in the identification's excitation, about its park angle.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExcitationSpec {
    /// Where it swings about, from its park angle [rad].
    #[serde(default)]
    pub center_offset_rad: f64,
    /// Amplitude [rad].
    pub amplitude_rad: f64,
    /// Frequency [Hz].
    pub frequency_hz: f64,
}

impl AxisProfile {
    /// The angle this axis takes in a pose whose arm angle is `arm_rad`: a gripper holds the
    /// pen, a locked axis its angle, an arm axis `arm_rad` (for the start seed and park; the
    /// validation requires each role's own key).
    fn pose_angle_rad(&self, arm_rad: Option<f64>) -> f64 {
        match self.role {
            AxisRole::Gripper => self.grip_rad.or(self.grip_m).unwrap_or(0.0),
            AxisRole::Locked => self.locked_angle_rad.unwrap_or(0.0),
            AxisRole::Arm => arm_rad.unwrap_or(0.0),
        }
    }

    /// Its angle in the IK's seed pose [rad].
    pub fn seed_rad(&self) -> f64 {
        self.pose_angle_rad(self.ik_seed_rad)
    }

    /// Its angle in the park pose [rad].
    pub fn park_pose_rad(&self) -> f64 {
        self.pose_angle_rad(self.park_rad)
    }
}
