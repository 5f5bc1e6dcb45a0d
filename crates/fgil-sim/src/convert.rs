//! The one place where rapier's glam types meet nalgebra (fgil-core's math).

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::glamx::{DQuat, DVec3};
use rapier3d_f64::math::Pose;

/// nalgebra vector → glam.
pub fn to_glam(v: &Vector3<f64>) -> DVec3 {
    DVec3::new(v.x, v.y, v.z)
}

/// glam vector → nalgebra.
pub fn to_na(v: DVec3) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// nalgebra rotation → glam.
pub fn rot_to_glam(q: &UnitQuaternion<f64>) -> DQuat {
    DQuat::from_xyzw(q.i, q.j, q.k, q.w)
}

/// nalgebra isometry → rapier pose.
pub fn pose_to_glam(iso: &Isometry3<f64>) -> Pose {
    Pose::from_parts(to_glam(&iso.translation.vector), rot_to_glam(&iso.rotation))
}

/// rapier pose → nalgebra isometry.
pub fn pose_to_na(pose: &Pose) -> Isometry3<f64> {
    let r = pose.rotation;
    Isometry3::from_parts(
        Translation3::from(to_na(pose.translation)),
        UnitQuaternion::new_normalize(Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}

/// URDF `<origin xyz rpy>` → isometry (R = Rz(yaw)·Ry(pitch)·Rx(roll)).
pub fn urdf_pose(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = *pose.xyz;
    let [r, p, yaw] = *pose.rpy;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, p, yaw),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_exact() {
        let iso = Isometry3::from_parts(
            Translation3::new(0.1, -0.2, 0.3),
            UnitQuaternion::from_euler_angles(0.3, -1.1, 2.0),
        );
        let back = pose_to_na(&pose_to_glam(&iso));
        assert!((back.to_homogeneous() - iso.to_homogeneous()).norm() < 1e-15);
    }
}
