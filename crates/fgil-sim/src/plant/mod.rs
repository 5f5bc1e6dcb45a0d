//! An arm (the CRANE-X7, or any profile's) as a rapier reduced-coordinate multibody, actuated by joint torques only.
//!
//! Built from the URDF with urdf-rs (not `rapier3d-urdf`, see STACK_NOTES): one rigid body per
//! link that moves, fixed children merged into their parent's mass properties, revolute joints
//! as multibody joints with the URDF limits, `<mimic>` joints welded or coupled ([`MimicMode`]). Each
//! actuated joint gets reflected rotor inertia (armature), viscous damping (implicit) and
//! Coulomb friction (rapier's dry joint friction, a constraint: no chatter at zero velocity).
//!
//! Per step `k` with period `dt`: the torques written since the last step are saturated to
//! `±τ_max`, applied as equal and opposite torques about the joint's world axis on the child
//! and parent bodies (a prismatic joint's as equal and opposite forces along it), rapier
//! integrates, and the encoders quantize `θ` to one pulse of the servo's 4096 per turn
//! (through the linkage of a prismatic axis).

use crate::convert::{pose_to_na, to_glam, to_na};
use crate::error::{SimError, SimResult};
use nalgebra::{Isometry3, Vector3};
use rapier3d_f64::prelude::*;
use std::collections::HashMap;

/// Physical parameters of one simulated arm, one entry per actuated axis.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantParams {
    /// Reflected rotor inertia added to each joint [kg·m²].
    pub armature_kgm2: Vec<f64>,
    /// Viscous friction [N·m·s/rad].
    pub viscous_nms_per_rad: Vec<f64>,
    /// Coulomb (dry) friction [N·m].
    pub coulomb_nm: Vec<f64>,
    /// Torque saturation [N·m].
    pub tau_max_nm: Vec<f64>,
    /// One encoder pulse of each axis [rad, or m on a prismatic axis's linkage]; 0 reads that
    /// axis unquantized.
    pub encoder_resolution: Vec<f64>,
    /// How `<mimic>` joints are simulated.
    pub mimic: MimicMode,
    /// The link the board pushes on and the operator's hand holds: the pen's nib.
    pub tool_link: String,
}

/// How a URDF `<mimic>` joint (the CRANE-X7's second finger) enters the multibody.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MimicMode {
    /// Its own DoF, kinematically coupled to the source joint (exact, one more DoF).
    Coupled,
    /// Welded to its parent at the joint's zero angle (one DoF fewer, no coupling). Right when
    /// the source joint holds still, as the gripper does while it holds the pen; the finger's
    /// 0.2 rad offset moves ~10 g by a few mm, a negligible change of the hand's inertia.
    Rigid,
}

impl PlantParams {
    /// The project's plant of an arm's profile: viscous friction = the profile's identified
    /// D (so the RFOB's friction model is right), the project's Coulomb friction and armature
    /// share of J_n, the controller's torque limits.
    pub fn from_profile(p: &fgil_core::robot::Profile) -> Self {
        // Project choices, not the lab's: 60 % of J_n is the rotor (the XM430's reduction
        // 353.5 makes it dominate); 0.02 N·m of Coulomb friction (the lab models none, the
        // URDF's 0.2 N·m is a Gazebo tag), at the servo: a linkage's axis sees it through it.
        const ARMATURE_SHARE_OF_J_N: f64 = 0.6;
        const COULOMB_NM: f64 = 0.02;
        Self {
            armature_kgm2: p.per_axis(|a| ARMATURE_SHARE_OF_J_N * a.nominal_inertia_kgm2),
            viscous_nms_per_rad: p.per_axis(|a| a.viscous_nms_per_rad),
            coulomb_nm: p.per_axis(|a| COULOMB_NM / a.servo.joint_per_servo_rad()),
            tau_max_nm: p.torque_limits_nm(),
            encoder_resolution: p.encoder_resolution(),
            mimic: MimicMode::Rigid,
            tool_link: p.tool_link.clone(),
        }
    }
}

/// One actuated axis in the rapier world.
#[derive(Debug, Clone)]
struct Axis {
    child: RigidBodyHandle,
    parent: RigidBodyHandle,
    /// Joint axis in the child body's frame.
    axis_in_child: Vector3<f64>,
    /// A prismatic joint (its coordinate a length, driven by a force), else revolute.
    prismatic: bool,
    link_id: usize,
}

/// Handles of one arm inside a [`rapier3d_f64::prelude::PhysicsWorld`].
#[derive(Debug, Clone)]
pub struct ArmBodies {
    axes: Vec<Axis>,
    bodies: Vec<RigidBodyHandle>,
    /// Body carrying each URDF link, and the link's pose in that body.
    link_body: HashMap<String, (RigidBodyHandle, Isometry3<f64>)>,
    multibody: MultibodyIndex,
    params: PlantParams,
    tau_cmd_nm: Vec<f64>,
    tau_applied_nm: Vec<f64>,
}

mod build;

impl ArmBodies {
    /// The tool link's name (the nib).
    pub fn tool_link(&self) -> &str {
        &self.params.tool_link
    }

    fn multibody_mut<'w>(&self, world: &'w mut PhysicsWorld) -> SimResult<&'w mut Multibody> {
        world
            .multibody_joints
            .get_multibody_mut(self.multibody)
            .ok_or_else(|| SimError::Config("arm multibody vanished".into()))
    }

    fn multibody<'w>(&self, world: &'w PhysicsWorld) -> SimResult<&'w Multibody> {
        world
            .multibody_joints
            .get_multibody(self.multibody)
            .ok_or_else(|| SimError::Config("arm multibody vanished".into()))
    }

    /// Armature, damping and dry friction per DoF; rapier's default damping (0.1) removed.
    fn configure_dofs(&self, world: &mut PhysicsWorld) -> SimResult<()> {
        let ids: Vec<usize> = {
            let mb = self.multibody(world)?;
            self.axes
                .iter()
                .map(|a| mb.link(a.link_id).map(|l| l.assembly_id()).unwrap_or(0))
                .collect()
        };
        let mb = self.multibody_mut(world)?;
        mb.damping_mut().fill(0.0);
        mb.armature_mut().fill(0.0);
        mb.frictions_mut().fill(0.0);
        for (i, &dof) in ids.iter().enumerate() {
            mb.armature_mut()[dof] = self.params.armature_kgm2[i];
            mb.damping_mut()[dof] = self.params.viscous_nms_per_rad[i];
            mb.frictions_mut()[dof] = self.params.coulomb_nm[i];
        }
        Ok(())
    }

    /// Number of actuated axes.
    pub fn n_axes(&self) -> usize {
        self.axes.len()
    }

    /// Parameters of this plant.
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// True joint angles θ [rad] (not quantized: the simulator's ground truth).
    pub fn true_angles(&self, world: &PhysicsWorld, theta_rad: &mut [f64]) -> SimResult<()> {
        let mb = self.multibody(world)?;
        for (a, out) in self.axes.iter().zip(theta_rad.iter_mut()) {
            *out = mb
                .link(a.link_id)
                .map(|l| l.joint().coords()[if a.prismatic { 0 } else { 3 }])
                .unwrap_or(0.0);
        }
        Ok(())
    }

    /// True joint velocities θ̇ [rad/s].
    pub fn true_velocities(&self, world: &PhysicsWorld, omega: &mut [f64]) -> SimResult<()> {
        let mb = self.multibody(world)?;
        let v = mb.generalized_velocity();
        for (a, out) in self.axes.iter().zip(omega.iter_mut()) {
            *out = mb
                .link(a.link_id)
                .map(|l| v[l.assembly_id()])
                .unwrap_or(0.0);
        }
        Ok(())
    }

    /// Encoder angles: θ quantized to the encoder's resolution.
    pub fn encoder_angles(&self, world: &PhysicsWorld, theta_rad: &mut [f64]) -> SimResult<()> {
        self.true_angles(world, theta_rad)?;
        for (t, &res) in theta_rad.iter_mut().zip(&self.params.encoder_resolution) {
            if res > 0.0 {
                *t = (*t / res).round() * res;
            }
        }
        Ok(())
    }

    /// Sets the torques applied at the next step (saturated there).
    pub fn write_torques(&mut self, tau_nm: &[f64]) -> SimResult<()> {
        if tau_nm.len() != self.axes.len() {
            return Err(SimError::Config(format!(
                "{} torques written to {} axes",
                tau_nm.len(),
                self.axes.len()
            )));
        }
        if let Some(i) = tau_nm.iter().position(|t| !t.is_finite()) {
            return Err(SimError::Config(format!(
                "non-finite torque {} on axis {i}",
                tau_nm[i]
            )));
        }
        self.tau_cmd_nm.copy_from_slice(tau_nm);
        Ok(())
    }

    /// Torques applied at the last step, after saturation [N·m].
    pub fn applied_torques(&self) -> &[f64] {
        &self.tau_applied_nm
    }

    /// Clears user forces on every body and applies the joint torques (call before each step).
    pub fn apply(&mut self, world: &mut PhysicsWorld) {
        for &h in &self.bodies {
            if let Some(b) = world.bodies.get_mut(h) {
                b.reset_forces(false);
                b.reset_torques(false);
            }
        }
        for (i, a) in self.axes.iter().enumerate() {
            let lim = self.params.tau_max_nm[i];
            let tau = self.tau_cmd_nm[i].clamp(-lim, lim);
            self.tau_applied_nm[i] = tau;
            let Some(child) = world.bodies.get(a.child) else {
                continue;
            };
            let w = child.position().rotation * to_glam(&a.axis_in_child);
            // a prismatic joint's force pair acts on one line, through the child's joint
            // origin (its body origin): no moment on the pair
            let at = child.position().translation;
            for (h, sign) in [(a.child, 1.0), (a.parent, -1.0)] {
                if let Some(b) = world.bodies.get_mut(h) {
                    match a.prismatic {
                        true => b.add_force_at_point(w * (sign * tau), at, false),
                        false => b.add_torque(w * (sign * tau), false),
                    }
                }
            }
        }
    }

    /// World pose of a URDF link.
    pub fn link_pose(&self, world: &PhysicsWorld, link: &str) -> SimResult<Isometry3<f64>> {
        let (h, pose) = self
            .link_body
            .get(link)
            .ok_or_else(|| SimError::Config(format!("no link `{link}`")))?;
        let b = world
            .bodies
            .get(*h)
            .ok_or_else(|| SimError::Config("body vanished".into()))?;
        Ok(pose_to_na(b.position()) * pose)
    }

    /// World velocity of a point fixed to a URDF link.
    pub fn point_velocity(
        &self,
        world: &PhysicsWorld,
        link: &str,
        p_world: &Vector3<f64>,
    ) -> Vector3<f64> {
        self.link_body
            .get(link)
            .and_then(|(h, _)| world.bodies.get(*h))
            .map(|b| to_na(b.velocity_at_point(to_glam(p_world))))
            .unwrap_or_else(Vector3::zeros)
    }

    /// World angular velocity of a URDF link [rad/s].
    pub fn link_angvel(&self, world: &PhysicsWorld, link: &str) -> Vector3<f64> {
        self.link_body
            .get(link)
            .and_then(|(h, _)| world.bodies.get(*h))
            .map(|b| to_na(b.angvel()))
            .unwrap_or_else(Vector3::zeros)
    }

    /// Adds a world force at a world point on a URDF link (after [`Self::apply`]).
    pub fn add_force_at(
        &self,
        world: &mut PhysicsWorld,
        link: &str,
        f: &Vector3<f64>,
        p: &Vector3<f64>,
    ) {
        if let Some((h, _)) = self.link_body.get(link) {
            if let Some(b) = world.bodies.get_mut(*h) {
                b.add_force_at_point(to_glam(f), to_glam(p), false);
            }
        }
    }

    /// Adds a world torque on a URDF link (after [`Self::apply`]).
    pub fn add_torque_on(&self, world: &mut PhysicsWorld, link: &str, t: &Vector3<f64>) {
        if let Some((h, _)) = self.link_body.get(link) {
            if let Some(b) = world.bodies.get_mut(*h) {
                b.add_torque(to_glam(t), false);
            }
        }
    }

    /// Teleports the arm to angles `theta_rad` at rest (for setting up a trial).
    pub fn set_angles(&mut self, world: &mut PhysicsWorld, theta_rad: &[f64]) -> SimResult<()> {
        let mut now = vec![0.0; self.axes.len()];
        self.true_angles(world, &mut now)?;
        let ids: Vec<(usize, f64)> = {
            let mb = self.multibody(world)?;
            self.axes
                .iter()
                .zip(theta_rad.iter().zip(&now))
                .map(|(a, (t, n))| {
                    (
                        mb.link(a.link_id).map(|l| l.assembly_id()).unwrap_or(0),
                        t - n,
                    )
                })
                .collect()
        };
        let mb = world
            .multibody_joints
            .get_multibody_mut(self.multibody)
            .ok_or_else(|| SimError::Config("arm multibody vanished".into()))?;
        let mut disp = vec![0.0; mb.ndofs()];
        for (dof, d) in ids {
            disp[dof] = d;
        }
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().fill(0.0);
        mb.forward_kinematics(&world.bodies, false);
        mb.update_rigid_bodies(&mut world.bodies, false);
        Ok(())
    }
}

/// A rapier world for the arm: gravity −z (standard), step `dt_secs`, no default damping.
/// `solver_iterations` act as substeps. Use 1: measured here, an 8-axis hold under exact
/// gravity compensation drifts < 2e-3 rad in 2 s at 1 iteration but 0.09 rad at 4 and 0.7 rad
/// at 16 (the user torques and gravity are not split across substeps the same way).
pub fn physics_world(dt_secs: f64, solver_iterations: usize) -> PhysicsWorld {
    let mut w = PhysicsWorld::new();
    w.gravity = rapier3d_f64::math::Vector::new(0.0, 0.0, -fgil_core::robot::STANDARD_GRAVITY);
    w.integration_parameters.dt = dt_secs;
    w.integration_parameters.num_solver_iterations = solver_iterations.max(1);
    w.integration_parameters.length_unit = 0.1;
    w
}
