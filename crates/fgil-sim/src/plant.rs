//! The CRANE-X7 as a rapier reduced-coordinate multibody, actuated by joint torques only.
//!
//! Built from the URDF with urdf-rs (not `rapier3d-urdf`, see STACK_NOTES): one rigid body per
//! link that moves, fixed children merged into their parent's mass properties, revolute joints
//! as multibody joints with the URDF limits, `<mimic>` joints welded or coupled ([`MimicMode`]). Each
//! actuated joint gets reflected rotor inertia (armature), viscous damping (implicit) and
//! Coulomb friction (rapier's dry joint friction, a constraint: no chatter at zero velocity).
//!
//! Per step `k` with period `dt`: the torques written since the last step are saturated to
//! `±τ_max`, applied as equal and opposite torques about the joint's world axis on the child
//! and parent bodies, rapier integrates, and the encoders quantize `θ` to 4096 pulses/rev.

use crate::convert::{pose_to_glam, pose_to_na, to_glam, to_na, urdf_pose};
use crate::error::{SimError, SimResult};
use nalgebra::{Isometry3, Matrix3, Vector3};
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
    /// Encoder resolution [pulses per revolution]; 0 disables quantization.
    pub encoder_pulses_per_rev: u32,
    /// How `<mimic>` joints are simulated.
    pub mimic: MimicMode,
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
    /// The project's CRANE-X7 plant ([`fgil_core::robot::crane_x7`]): viscous friction = the
    /// lab's identified D (so the RFOB's friction model is right), the project's Coulomb
    /// friction and armature share of J_n, the controller's torque limits.
    pub fn crane_x7() -> Self {
        use fgil_core::robot::crane_x7 as x7;
        Self {
            armature_kgm2: x7::J_N_KGM2
                .iter()
                .map(|j| x7::ARMATURE_SHARE_OF_J_N * j)
                .collect(),
            viscous_nms_per_rad: x7::VISCOUS_NMS_PER_RAD.to_vec(),
            coulomb_nm: vec![x7::SIM_COULOMB_NM; x7::N_AXES],
            tau_max_nm: x7::TAU_MAX_NM.to_vec(),
            encoder_pulses_per_rev: x7::ENCODER_PULSES_PER_REV,
            mimic: MimicMode::Rigid,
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

struct LinkMass {
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
}

fn link_mass(link: &urdf_rs::Link) -> LinkMass {
    let i = &link.inertial;
    let frame = urdf_pose(&i.origin);
    let r = frame.rotation.to_rotation_matrix();
    let t = &i.inertia;
    let local = Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    LinkMass {
        mass: i.mass.value,
        com: frame.translation.vector,
        inertia: r.matrix() * local * r.matrix().transpose(),
    }
}

/// Adds `other`, given in a frame placed at `pose` in `acc`'s frame, to `acc` (parallel axes).
fn merge(acc: &mut LinkMass, other: &LinkMass, pose: &Isometry3<f64>) {
    let m = acc.mass + other.mass;
    if m <= 0.0 {
        return;
    }
    let r = pose.rotation.to_rotation_matrix();
    let c2 = pose * nalgebra::Point3::from(other.com);
    let com = (acc.com * acc.mass + c2.coords * other.mass) / m;
    let shift = |mass: f64, c: Vector3<f64>| {
        let d = c - com;
        mass * (Matrix3::identity() * d.dot(&d) - d * d.transpose())
    };
    let i2 = r.matrix() * other.inertia * r.matrix().transpose();
    acc.inertia = acc.inertia + shift(acc.mass, acc.com) + i2 + shift(other.mass, c2.coords);
    acc.com = com;
    acc.mass = m;
}

impl ArmBodies {
    /// Builds the arm described by `urdf_text` into `world`, its root fixed at `world_from_base`,
    /// with the actuated axes in the order of `axes` (URDF joint names).
    pub fn build(
        world: &mut PhysicsWorld,
        urdf_text: &str,
        axes: &[&str],
        params: PlantParams,
        world_from_base: &Isometry3<f64>,
    ) -> SimResult<Self> {
        let robot =
            urdf_rs::read_from_string(urdf_text).map_err(|e| SimError::Urdf(e.to_string()))?;
        for (what, len) in [
            ("armature_kgm2", params.armature_kgm2.len()),
            ("viscous_nms_per_rad", params.viscous_nms_per_rad.len()),
            ("coulomb_nm", params.coulomb_nm.len()),
            ("tau_max_nm", params.tau_max_nm.len()),
        ] {
            if len != axes.len() {
                return Err(SimError::Config(format!(
                    "plant parameter {what} has {len} entries for {} axes",
                    axes.len()
                )));
            }
        }
        let links: HashMap<&str, &urdf_rs::Link> =
            robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
        let children: HashMap<&str, Vec<&urdf_rs::Joint>> =
            robot.joints.iter().fold(HashMap::new(), |mut m, j| {
                m.entry(j.parent.link.as_str()).or_default().push(j);
                m
            });
        let is_child: std::collections::HashSet<&str> =
            robot.joints.iter().map(|j| j.child.link.as_str()).collect();
        let root = robot
            .links
            .iter()
            .find(|l| !is_child.contains(l.name.as_str()))
            .ok_or_else(|| SimError::Urdf("no root link".into()))?;

        // Pass 1: group links into bodies (a moving joint starts a body; fixed joints merge).
        struct Group<'a> {
            link: &'a str,
            parent_group: Option<usize>,
            joint: Option<&'a urdf_rs::Joint>,
            parent_from_link: Isometry3<f64>, // joint origin in the parent *body* frame
            mass: LinkMass,
        }
        let mut groups: Vec<Group> = Vec::new();
        let mut link_group: HashMap<String, (usize, Isometry3<f64>)> = HashMap::new();
        let mut stack = vec![(root.name.as_str(), None::<&urdf_rs::Joint>, None::<usize>)];
        while let Some((name, joint, parent_group)) = stack.pop() {
            let link = links[name];
            let lm = link_mass(link);
            let rigid_mimic = params.mimic == MimicMode::Rigid;
            let moving = joint.is_some_and(|j| {
                let welded = rigid_mimic && j.mimic.is_some();
                !matches!(j.joint_type, urdf_rs::JointType::Fixed) && !welded
            });
            let origin = joint
                .map(|j| urdf_pose(&j.origin))
                .unwrap_or_else(Isometry3::identity);
            if moving || joint.is_none() {
                let (pg, pose_in_pg) = match parent_group {
                    Some(_) => {
                        let (g, p) =
                            link_group[&joint.map(|j| j.parent.link.clone()).unwrap_or_default()];
                        (Some(g), p * origin)
                    }
                    None => (None, Isometry3::identity()),
                };
                groups.push(Group {
                    link: name,
                    parent_group: pg,
                    joint,
                    parent_from_link: pose_in_pg,
                    mass: lm,
                });
                link_group.insert(name.to_string(), (groups.len() - 1, Isometry3::identity()));
            } else if let Some(j) = joint {
                let (g, p) = link_group[&j.parent.link];
                let pose = p * origin;
                merge(&mut groups[g].mass, &lm, &pose);
                link_group.insert(name.to_string(), (g, pose));
            }
            let g_here = link_group[name].0;
            if let Some(kids) = children.get(name) {
                for j in kids.iter().rev() {
                    stack.push((j.child.link.as_str(), Some(*j), Some(g_here)));
                }
            }
        }

        // Pass 2: rapier bodies and multibody joints.
        let mut handles = Vec::with_capacity(groups.len());
        for (gi, g) in groups.iter().enumerate() {
            let mp = MassProperties::with_inertia_matrix(
                to_glam(&g.mass.com),
                g.mass.mass.max(1e-6),
                rapier3d_f64::math::Matrix::from_cols_array(&[
                    g.mass.inertia[(0, 0)],
                    g.mass.inertia[(1, 0)],
                    g.mass.inertia[(2, 0)],
                    g.mass.inertia[(0, 1)],
                    g.mass.inertia[(1, 1)],
                    g.mass.inertia[(2, 1)],
                    g.mass.inertia[(0, 2)],
                    g.mass.inertia[(1, 2)],
                    g.mass.inertia[(2, 2)],
                ]),
            );
            let builder = if gi == 0 {
                RigidBodyBuilder::fixed()
            } else {
                RigidBodyBuilder::dynamic()
            };
            let h = world.insert_body(
                builder
                    .pose(pose_to_glam(world_from_base))
                    .additional_mass_properties(mp)
                    .can_sleep(false),
            );
            handles.push(h);
        }
        let mut joint_of_group: HashMap<usize, MultibodyJointHandle> = HashMap::new();
        for (gi, g) in groups.iter().enumerate().skip(1) {
            let Some(j) = g.joint else { continue };
            let pg = g
                .parent_group
                .ok_or_else(|| SimError::Urdf(format!("{} has no parent", g.link)))?;
            let axis = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]).normalize();
            let joint = revolute_joint(&g.parent_from_link, &axis, j)?;
            let jh = world
                .insert_multibody_joint(handles[pg], handles[gi], joint)
                .ok_or_else(|| SimError::Urdf(format!("joint {} closes a loop", j.name)))?;
            joint_of_group.insert(gi, jh);
        }
        let first = *joint_of_group
            .values()
            .next()
            .ok_or_else(|| SimError::Urdf("no moving joint".into()))?;
        let link_id = |world: &PhysicsWorld, gi: usize| -> SimResult<usize> {
            let l = world
                .multibody_joints
                .rigid_body_link(handles[gi])
                .ok_or_else(|| SimError::Urdf("link not in multibody".into()))?;
            Ok(l.id)
        };
        let multibody = world
            .multibody_joints
            .get(first)
            .and_then(|_| {
                world
                    .multibody_joints
                    .rigid_body_link(handles[0])
                    .map(|l| l.multibody)
            })
            .ok_or_else(|| SimError::Urdf("multibody not found".into()))?;

        let mut out_axes = Vec::with_capacity(axes.len());
        for name in axes {
            let gi = groups
                .iter()
                .position(|g| g.joint.is_some_and(|j| j.name == *name))
                .ok_or_else(|| SimError::Urdf(format!("URDF lacks the actuated joint `{name}`")))?;
            let j = groups[gi]
                .joint
                .ok_or_else(|| SimError::Urdf(format!("{name} is the root")))?;
            out_axes.push(Axis {
                child: handles[gi],
                parent: handles[groups[gi].parent_group.unwrap_or(0)],
                axis_in_child: Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2])
                    .normalize(),
                link_id: link_id(world, gi)?,
            });
        }
        // Mimic joints: rapier couplings q2 = coeff·q1 + offset.
        let mut couplings = Vec::new();
        for (gi, g) in groups.iter().enumerate() {
            if params.mimic == MimicMode::Rigid {
                break;
            }
            let Some(m) = g.joint.and_then(|j| j.mimic.as_ref()) else {
                continue;
            };
            let src = groups
                .iter()
                .position(|s| s.joint.is_some_and(|j| j.name == m.joint))
                .ok_or_else(|| SimError::Urdf(format!("mimic source `{}` not found", m.joint)))?;
            couplings.push(MultibodyDofCoupling {
                link1: link_id(world, src)?,
                dof1: 0,
                axis1: 3,
                link2: link_id(world, gi)?,
                dof2: 0,
                axis2: 3,
                coeff: m.multiplier.unwrap_or(1.0),
                offset: m.offset.unwrap_or(0.0),
            });
        }
        let mut link_body = HashMap::new();
        for (name, (g, pose)) in &link_group {
            link_body.insert(name.clone(), (handles[*g], *pose));
        }
        let n = axes.len();
        let arm = Self {
            axes: out_axes,
            bodies: handles,
            link_body,
            multibody,
            params,
            tau_cmd_nm: vec![0.0; n],
            tau_applied_nm: vec![0.0; n],
        };
        let mb = world
            .multibody_joints
            .get_multibody_mut(arm.multibody)
            .ok_or_else(|| SimError::Config("arm multibody vanished".into()))?;
        mb.forward_kinematics(&world.bodies, true);
        for c in couplings {
            mb.add_dof_coupling(c);
        }
        arm.configure_dofs(world)?;
        Ok(arm)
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
                .map(|l| l.joint().coords()[3])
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
        if self.params.encoder_pulses_per_rev > 0 {
            let res = std::f64::consts::TAU / f64::from(self.params.encoder_pulses_per_rev);
            for t in theta_rad.iter_mut() {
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
            if let Some(b) = world.bodies.get_mut(a.child) {
                b.add_torque(w * tau, false);
            }
            if let Some(b) = world.bodies.get_mut(a.parent) {
                b.add_torque(-w * tau, false);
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

/// A revolute multibody joint reproducing URDF's `child = parent · origin · Rot(axis, q)`:
/// rapier rotates about the joint frame's x axis, so both frames carry the rotation taking x
/// to the URDF axis.
fn revolute_joint(
    parent_from_joint: &Isometry3<f64>,
    axis: &Vector3<f64>,
    j: &urdf_rs::Joint,
) -> SimResult<GenericJoint> {
    if !matches!(
        j.joint_type,
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous
    ) {
        return Err(SimError::Urdf(format!(
            "joint `{}`: only revolute joints are simulated",
            j.name
        )));
    }
    let x_to_axis =
        nalgebra::UnitQuaternion::rotation_between(&Vector3::x(), axis).unwrap_or_else(|| {
            nalgebra::UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
        });
    let frame1 = parent_from_joint
        * nalgebra::Isometry3::from_parts(nalgebra::Translation3::identity(), x_to_axis);
    let frame2 = nalgebra::Isometry3::from_parts(nalgebra::Translation3::identity(), x_to_axis);
    let mut b = RevoluteJointBuilder::new(rapier3d_f64::math::Vector::X).contacts_enabled(false);
    if matches!(j.joint_type, urdf_rs::JointType::Revolute) && j.limit.lower < j.limit.upper {
        b = b.limits([j.limit.lower, j.limit.upper]);
    }
    let mut joint: GenericJoint = b.build().into();
    joint.set_local_frame1(pose_to_glam(&frame1));
    joint.set_local_frame2(pose_to_glam(&frame2));
    Ok(joint)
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
