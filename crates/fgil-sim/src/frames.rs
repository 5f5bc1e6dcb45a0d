//! The board's frame in the world and the pen-down start pose: where the simulator, the
//! planner and the metrics put a point of a drawing.

use crate::board::BoardParams;
use crate::error::SimResult;
use fgil_core::robot::{PenHold, Profile, Robot};
use nalgebra::{Matrix3, Rotation3, Vector3};

/// The pen-down orientation of the nib frame: tool z along world −z.
pub fn pen_down() -> Rotation3<f64> {
    Rotation3::from_matrix_unchecked(Matrix3::new(-1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0))
}

/// Board (u, v, height above the board) → world.
pub fn board_to_world(b: &BoardParams, uvz: [f64; 3]) -> Vector3<f64> {
    Vector3::new(
        b.center_xy_m[0] + uvz[1],
        b.center_xy_m[1] - uvz[0],
        b.surface_z_m() + uvz[2],
    )
}

/// World → board (u, v).
pub fn world_to_board(b: &BoardParams, p: &Vector3<f64>) -> [f64; 2] {
    [b.center_xy_m[1] - p.y, p.x - b.center_xy_m[0]]
}

/// Start angles of `profile`'s arm with the nib at `p` pen-down (the whole orientation, or
/// the pen's axis only, as the profile holds the pen): fgil-core's QP IK (joint
/// limits as bounds, only the profile's arm axes free) iterated from the profile's seed to
/// 0.1 nm and 1 nrad; the planner starts its plans from the same pose.
pub fn start_angles(profile: &Profile, robot: &Robot, p: &Vector3<f64>) -> SimResult<Vec<f64>> {
    use fgil_core::robot::ik::{DiffIk, IkParams, NibGoal, Orientation};
    let ik = DiffIk::new(robot, IkParams::for_nib(profile.nib_axes(), 0.2))?;
    let orientation = match profile.pen_hold {
        PenHold::Full => Orientation::Full(pen_down()),
        PenHold::Axis => Orientation::Axis {
            tool: Vector3::z(),
            world: -Vector3::z(),
        },
    };
    let goal = NibGoal {
        position_world_m: *p,
        orientation,
    };
    Ok(ik.solve(robot, &profile.ik_seed_rad(), &goal, 1e-10, 1e-9, 400)?)
}
