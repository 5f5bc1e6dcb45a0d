"""The lower layer's vector layout, fixed once (SPEC §1) and stored in every weight file."""

from __future__ import annotations

#: Input blocks (7 DOF each): current state, then the upper layer's point 10 NN steps ahead.
INPUT_ORDER = ("theta", "omega", "tau", "theta_upper", "omega_upper")
#: Output blocks: predicted next state, then next action (command).
OUTPUT_ORDER = ("theta", "omega", "tau", "theta_cmd", "omega_cmd", "tau_cmd")
#: The 7 DOF the network sees: CRANE-X7 J1, J2, J4..J7 and the hand (J3, the twist, is locked).
CRANE_X7_DOF_NAMES = (
    "crane_x7_shoulder_fixed_part_pan_joint",
    "crane_x7_shoulder_revolute_part_tilt_joint",
    "crane_x7_upper_arm_revolute_part_rotate_joint",
    "crane_x7_lower_arm_fixed_part_joint",
    "crane_x7_lower_arm_revolute_part_joint",
    "crane_x7_wrist_joint",
    "crane_x7_gripper_finger_a_joint",
)
