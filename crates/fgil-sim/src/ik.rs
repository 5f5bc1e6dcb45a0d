//! Start poses by damped-least-squares inverse kinematics on fgil-core's robot model.

use crate::error::{SimError, SimResult};
use fgil_core::robot::Robot;
use nalgebra::{DMatrix, DVector, Rotation3, Vector3};

/// Joint angles putting the nib at `p_world` with orientation `r_world`, moving only `active`
/// axes from `seed`; the others keep their seed value.
pub fn solve(
    robot: &Robot,
    seed: &[f64],
    active: &[usize],
    p_world: &Vector3<f64>,
    r_world: &Rotation3<f64>,
) -> SimResult<Vec<f64>> {
    let mut q = seed.to_vec();
    let joints = robot.joints();
    let lambda = 0.05;
    // Quaternions: the log of a rotation matrix product can hit acos(1 + ε) = NaN.
    let r_goal = nalgebra::UnitQuaternion::from_rotation_matrix(r_world);
    for _ in 0..400 {
        let pose = robot.forward_kinematics(&q)?;
        let e_p = p_world - pose.translation.vector;
        let e_r = (r_goal * pose.rotation.inverse()).scaled_axis();
        let e = DVector::from_iterator(6, e_p.iter().chain(e_r.iter()).copied());
        if e_p.norm() < 1e-7 && e_r.norm() < 1e-6 {
            return Ok(q);
        }
        let j_full = robot.jacobian(&q)?;
        let j = DMatrix::from_fn(6, active.len(), |r, c| j_full[(r, active[c])]);
        let jjt = &j * j.transpose() + DMatrix::identity(6, 6) * lambda * lambda;
        let dq = j.transpose()
            * jjt
                .lu()
                .solve(&e)
                .ok_or_else(|| SimError::Config("IK: singular".into()))?;
        for (c, &a) in active.iter().enumerate() {
            q[a] = (q[a] + dq[c].clamp(-0.2, 0.2)).clamp(joints[a].lower, joints[a].upper);
        }
    }
    Err(SimError::Config(format!(
        "no joint angles put the nib at ({:.3}, {:.3}, {:.3}) m pen-down within the joint limits",
        p_world.x, p_world.y, p_world.z
    )))
}
