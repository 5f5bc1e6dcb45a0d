//! The profile's tables apart from the axes: the safety thresholds and the writing set-up.

use serde::Deserialize;

/// The safety supervisor's thresholds beside the per-axis velocity guard.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyProfile {
    /// The tracking guard under position tracking (playback, teleoperation's leader) [rad].
    pub tracking_error_rad: f64,
    /// The tracking guard against the network's held angle command [rad].
    pub command_tracking_error_rad: f64,
    /// An axis at its torque limit for more than this [s] …
    pub max_saturated_secs: f64,
    /// … in total within the last this long [s] faults.
    pub saturation_window_secs: f64,
}

/// How the arm holds the pen against the board: what its start pose, its planned joint paths
/// and the simulated operator's hand prescribe of the nib frame's orientation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PenHold {
    /// The whole pen-down orientation (an arm with six or more nib axes: the CRANE-X7's
    /// six, the paper's).
    Full,
    /// Only the pen's axis, along the board's normal; its spin about that axis is free (an
    /// arm with fewer: the OpenMANIPULATOR-X's four place the nib and point the pen, and the
    /// spin follows the base's yaw).
    Axis,
}

/// Where the board stands in the URDF's root frame.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoardPlacement {
    /// Height of the board's base surface [m] (the study's `h` is above it).
    pub base_z_m: f64,
    /// The writing centre on the board, x and y [m].
    pub center_xy_m: [f64; 2],
    /// How far from the base's vertical axis the arm writes [m]: a drawing reaching farther
    /// is refused before it runs.
    pub reach_m: f64,
}
