//! The CRANE-X7 profile: every number of the arm and of the paper's set-up on it, once. The
//! parameter structs' `crane_x7()` constructors, the simulator, the CLI defaults, the Python
//! bindings and `python/fgil` read these constants; none restates them.
//!
//! Sources (`shared/crane_x7/` in the project's brief): the joint names and limits are the
//! URDF's (`assets/crane_x7/crane_x7_pen.urdf`, from RT's `crane_x7_description`); the
//! controller and observer values are the lab's public ones (`params.yaml`,
//! `bilateral_yamane_sakaino_style`, yamaneco28 `control_params.h` l.2–18); the rates and the
//! PID are the paper's.

use crate::blocks::pid::NnPidGains;

/// Number of controlled axes: J1..J7 and the gripper.
pub const N_AXES: usize = 8;

/// The controlled axes, in order (URDF joint names): RT's J1..J7 and the gripper's finger a.
pub const AXES: [&str; N_AXES] = [
    "crane_x7_shoulder_fixed_part_pan_joint",
    "crane_x7_shoulder_revolute_part_tilt_joint",
    "crane_x7_upper_arm_revolute_part_twist_joint",
    "crane_x7_upper_arm_revolute_part_rotate_joint",
    "crane_x7_lower_arm_fixed_part_joint",
    "crane_x7_lower_arm_revolute_part_joint",
    "crane_x7_wrist_joint",
    "crane_x7_gripper_finger_a_joint",
];

/// The axis the paper locks by position control (RT's J3, the upper-arm twist).
pub const LOCKED_AXIS: usize = 2;

/// The angle the locked axis is held at [rad].
pub const LOCKED_ANGLE_RAD: f64 = 0.0;

/// The 7 axes the network sees: all but the locked one.
pub const LEARNED_AXES: [usize; N_AXES - 1] = [0, 1, 3, 4, 5, 6, 7];

/// The gripper's axis (finger a).
pub const GRIPPER_AXIS: usize = 7;

/// The arm's axes that place the nib: all but the locked twist joint and the gripper.
pub const NIB_AXES: [usize; N_AXES - 2] = [0, 1, 3, 4, 5, 6];

/// A pose near the writing posture (elbow up, pen down over the board centre) from which the
/// start-pose IK begins [rad].
pub const IK_SEED_RAD: [f64; N_AXES] = [0.0, -0.35, 0.0, -2.2, 0.0, -0.6, 0.0, GRIP_PEN_RAD];

/// The gripper angle that holds the pen [rad].
pub const GRIP_PEN_RAD: f64 = 0.2;

/// The rest pose of a stop that parks the arm (`fgil-hw park`, `--on-stop park`) [rad]: the
/// project's choice, the upper arm upright and the forearm level (a small gravity torque on
/// J2, every axis well inside its limits), the pen pointing down with the nib 25 cm out and
/// 14 cm above the board, still gripped. (Folding the forearm down along the upper arm put
/// the nib below the board's plane.)
pub const PARK_RAD: [f64; N_AXES] = [0.0, 0.0, 0.0, -1.57, 0.0, -1.5, 0.0, GRIP_PEN_RAD];

/// The project's URDF with the hand and pen (`assets/crane_x7/crane_x7_pen.urdf`); the joint
/// limits are read from it.
pub const PEN_URDF: &str = include_str!("../../../../assets/crane_x7/crane_x7_pen.urdf");

/// The pen's mass in [`PEN_URDF`] [kg] (checked against the file by a test).
pub const PEN_MASS_KG: f64 = 0.02;

/// The tool link of [`PEN_URDF`]: the pen's nib.
pub const TOOL_LINK: &str = "pen_nib_link";

/// Control period [s]: the paper's 500 Hz loop.
pub const CONTROL_PERIOD_SECS: f64 = 0.002;

/// Control ticks per NN step (20 ms), the paper's.
pub const NN_EVERY_TICKS: u32 = 10;

/// NN steps per upper-layer chunk (200 ms; also the chunk length), the paper's.
pub const UPPER_EVERY_NN: u32 = 10;

/// Nominal inertia J_n per axis [kg·m²] (dominated by the reflected rotor inertia).
pub const J_N_KGM2: [f64; N_AXES] = [
    0.012258, 0.11299, 0.012028, 0.04, 0.005676, 0.0066, 0.006281, 0.006891,
];

/// Position gain of the 4-channel and hold laws [1/s²] (natural frequency √Kp rad/s).
pub const KP_PER_S2: [f64; N_AXES] = [256.0, 196.0, 961.0, 144.0, 289.0, 324.0, 144.0, 324.0];

/// Velocity gain of the same laws [1/s].
pub const KD_PER_S: [f64; N_AXES] = [40.0, 28.0, 66.0, 24.0, 34.0, 36.0, 24.0, 36.0];

/// Force gain of the 4-channel law [–].
pub const KF: [f64; N_AXES] = [0.70, 0.70, 1.0, 1.0, 0.80, 1.0, 0.80, 1.0];

/// Dynamixel current register unit (present and goal current) [A] (XM430/XM540 control table).
pub const CURRENT_LSB_A: f64 = 2.69e-3;

/// Dynamixel velocity register unit [rpm] (present velocity).
pub const VELOCITY_LSB_RPM: f64 = 0.229;

/// Torque constant of the XM430-W350 [N·m/A]: stall 4.1 N·m at 2.3 A (12 V).
pub const XM430_TORQUE_CONSTANT_NM_PER_A: f64 = 1.783;

/// Torque constant of the XM540-W270 [N·m/A]: stall 10.6 N·m at 4.4 A (12 V).
pub const XM540_TORQUE_CONSTANT_NM_PER_A: f64 = 2.409;

/// The factor the lab's code applies to the torque constant in its current clamps [–].
pub const LAB_TORQUE_CLAMP_SCALE: f64 = 1.3;

/// Torque limit of an XM430-W350 axis [N·m]: the lab code's goal-current clamp, 526 units ×
/// 2.69 mA, times its torque constant 1.783 N·m/A × 1.3 (= 2.318 N·m/A) → 3.28 N·m.
pub const TAU_MAX_XM430_NM: f64 =
    526.0 * CURRENT_LSB_A * XM430_TORQUE_CONSTANT_NM_PER_A * LAB_TORQUE_CLAMP_SCALE;

/// Torque limit of the XM540-W270 axis (J2) [N·m]: 1006 units × 2.69 mA × 2.409 × 1.3
/// (= 3.132 N·m/A) → 8.47 N·m.
pub const TAU_MAX_XM540_NM: f64 =
    1006.0 * CURRENT_LSB_A * XM540_TORQUE_CONSTANT_NM_PER_A * LAB_TORQUE_CLAMP_SCALE;

/// Torque limit per axis [N·m].
pub const TAU_MAX_NM: [f64; N_AXES] = [
    TAU_MAX_XM430_NM,
    TAU_MAX_XM540_NM,
    TAU_MAX_XM430_NM,
    TAU_MAX_XM430_NM,
    TAU_MAX_XM430_NM,
    TAU_MAX_XM430_NM,
    TAU_MAX_XM430_NM,
    TAU_MAX_XM430_NM,
];

/// The lab's velocity abort [rad/s]: its loop ends when |θ̇| of an axis exceeds these (J1…J7,
/// gripper; the lab's `params.h` l.25, `../shared/crane_x7/NOTES.md` §2.1). The supervisor's
/// velocity guard. Measured peaks here: 0.8 rad/s (the LSTM on "ABCD"), 0.63 rad/s (the 70
/// teleoperation trials, leader and follower).
pub const VELOCITY_LIMIT_RAD_S: [f64; N_AXES] = [6.0, 6.0, 2.0, 6.0, 8.0, 8.0, 20.0, 20.0];

/// The tracking guard under position tracking (playback's record, teleoperation's leader)
/// [rad]: a project choice, 2.5× the largest error measured in normal runs (0.039 rad, J4 in
/// playback of a planned text; 0.023 rad over the 70 teleoperation trials). The playback
/// runaway of docs/safety.md passes it with the nib 4 cm off its path.
pub const TRACKING_ERROR_RAD: f64 = 0.1;

/// The tracking guard against the network's held angle command [rad]: a project choice, 2.3×
/// the largest |θ^cmd − θ| measured in normal autonomous runs (0.151 rad, the LSTM + PID on
/// "ABCD"; 0.138 rad the shipped MLP + PID): the hybrid law trades position for force, so an
/// arm pressing the board stands off its angle command.
pub const COMMAND_TRACKING_ERROR_RAD: f64 = 0.35;

/// The saturation guard: an axis at its torque limit for more than this [s] …
pub const MAX_SATURATED_SECS: f64 = 0.05;

/// … in total within the last this long [s] (a project choice: no normal run measured
/// saturates at all; the playback runaway spends 19 % of its ticks there).
pub const SATURATION_WINDOW_SECS: f64 = 0.5;

/// One cutoff g per axis for the velocity pseudo-derivative, the DOB and the RFOB [rad/s]
/// ("擬似微分、DOBともにカットオフ周波数").
pub const OBSERVER_CUTOFF_RAD_S: [f64; N_AXES] = [15.0, 15.0, 20.0, 20.0, 20.0, 20.0, 20.0, 20.0];

/// Identified viscous friction D per axis [N·m·s/rad] (the lab models no Coulomb friction).
pub const VISCOUS_NMS_PER_RAD: [f64; N_AXES] =
    [0.0501, 0.0, 0.242, 0.0, 0.040, 0.0391, 0.05, 0.021];

/// Encoder resolution: Dynamixel present position, pulses per revolution.
pub const ENCODER_PULSES_PER_REV: u32 = 4096;

/// The paper's PID gains around the network: Kp 2.0 [rad/rad], Ki 0 [1/s], Kd 0.2 [s].
pub const PAPER_PID_GAINS: NnPidGains = NnPidGains::new(2.0, 0.0, 0.2);

/// Cutoff of the PID's pseudo-derivative of `u` [Hz], the paper's.
pub const PID_DERIVATIVE_CUTOFF_HZ: f64 = 0.3;

/// Network commands stay this far inside the URDF's joint limits [rad]; a project choice.
pub const COMMAND_LIMIT_MARGIN_RAD: f64 = 0.02;
