//! Building an arm from its URDF: links grouped into bodies (fixed joints merged), rapier bodies
//! and multibody joints, the actuated axes in the caller's order, mimic couplings.

use super::{ArmBodies, Axis, MimicMode, PlantParams};
use crate::convert::{pose_to_glam, to_glam, urdf_pose};
use crate::error::{SimError, SimResult};
use nalgebra::{Isometry3, Matrix3, Vector3};
use rapier3d_f64::prelude::*;
use std::collections::HashMap;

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

/// A body of the multibody: a link that moves and the fixed links merged into it.
struct Group<'a> {
    link: &'a str,
    parent_group: Option<usize>,
    joint: Option<&'a urdf_rs::Joint>,
    /// The joint origin in the parent *body* frame.
    parent_from_link: Isometry3<f64>,
    mass: LinkMass,
}

/// Each URDF link's body (group index) and its pose in that body.
type LinkGroups = HashMap<String, (usize, Isometry3<f64>)>;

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
        check_lengths(&params, axes.len())?;
        let (groups, link_group) = group_links(&robot, params.mimic)?;
        let handles = insert_bodies(world, &groups, world_from_base);
        let multibody = insert_joints(world, &groups, &handles)?;
        let out_axes = actuated_axes(world, &groups, &handles, axes)?;
        let couplings = match params.mimic {
            MimicMode::Rigid => Vec::new(),
            MimicMode::Coupled => mimic_couplings(world, &groups, &handles)?,
        };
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
}

fn check_lengths(params: &PlantParams, n_axes: usize) -> SimResult<()> {
    for (what, len) in [
        ("armature_kgm2", params.armature_kgm2.len()),
        ("viscous_nms_per_rad", params.viscous_nms_per_rad.len()),
        ("coulomb_nm", params.coulomb_nm.len()),
        ("encoder_resolution", params.encoder_resolution.len()),
        ("tau_max_nm", params.tau_max_nm.len()),
    ] {
        if len != n_axes {
            return Err(SimError::Config(format!(
                "plant parameter {what} has {len} entries for {n_axes} axes"
            )));
        }
    }
    Ok(())
}

/// Groups the links into bodies, depth first from the root: a moving joint starts a body, a
/// fixed joint (or a welded mimic) merges its child into the parent's body.
fn group_links(
    robot: &urdf_rs::Robot,
    mimic: MimicMode,
) -> SimResult<(Vec<Group<'_>>, LinkGroups)> {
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
    let mut groups: Vec<Group> = Vec::new();
    let mut link_group: LinkGroups = HashMap::new();
    let mut stack = vec![(root.name.as_str(), None::<&urdf_rs::Joint>, None::<usize>)];
    while let Some((name, joint, parent_group)) = stack.pop() {
        let lm = link_mass(links[name]);
        let moving = joint.is_some_and(|j| {
            let welded = mimic == MimicMode::Rigid && j.mimic.is_some();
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
    Ok((groups, link_group))
}

/// One rapier body per group (the root fixed), all at the base pose until forward kinematics.
fn insert_bodies(
    world: &mut PhysicsWorld,
    groups: &[Group<'_>],
    world_from_base: &Isometry3<f64>,
) -> Vec<RigidBodyHandle> {
    let mut handles = Vec::with_capacity(groups.len());
    for (gi, g) in groups.iter().enumerate() {
        let i = &g.mass.inertia;
        let mp = MassProperties::with_inertia_matrix(
            to_glam(&g.mass.com),
            g.mass.mass.max(1e-6),
            rapier3d_f64::math::Matrix::from_cols_array(&[
                i[(0, 0)],
                i[(1, 0)],
                i[(2, 0)],
                i[(0, 1)],
                i[(1, 1)],
                i[(2, 1)],
                i[(0, 2)],
                i[(1, 2)],
                i[(2, 2)],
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
    handles
}

/// The revolute multibody joints between the groups; returns the multibody they form.
fn insert_joints(
    world: &mut PhysicsWorld,
    groups: &[Group<'_>],
    handles: &[RigidBodyHandle],
) -> SimResult<MultibodyIndex> {
    let mut any_joint = false;
    for (gi, g) in groups.iter().enumerate().skip(1) {
        let Some(j) = g.joint else { continue };
        let pg = g
            .parent_group
            .ok_or_else(|| SimError::Urdf(format!("{} has no parent", g.link)))?;
        let axis = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]).normalize();
        let joint = movable_joint(&g.parent_from_link, &axis, j)?;
        world
            .insert_multibody_joint(handles[pg], handles[gi], joint)
            .ok_or_else(|| SimError::Urdf(format!("joint {} closes a loop", j.name)))?;
        any_joint = true;
    }
    if !any_joint {
        return Err(SimError::Urdf("no moving joint".into()));
    }
    world
        .multibody_joints
        .rigid_body_link(handles[0])
        .map(|l| l.multibody)
        .ok_or_else(|| SimError::Urdf("multibody not found".into()))
}

fn link_id(world: &PhysicsWorld, handle: RigidBodyHandle) -> SimResult<usize> {
    let l = world
        .multibody_joints
        .rigid_body_link(handle)
        .ok_or_else(|| SimError::Urdf("link not in multibody".into()))?;
    Ok(l.id)
}

/// The actuated axes, in the order of `axes` (URDF joint names).
fn actuated_axes(
    world: &PhysicsWorld,
    groups: &[Group<'_>],
    handles: &[RigidBodyHandle],
    axes: &[&str],
) -> SimResult<Vec<Axis>> {
    let mut out = Vec::with_capacity(axes.len());
    for name in axes {
        let gi = groups
            .iter()
            .position(|g| g.joint.is_some_and(|j| j.name == *name))
            .ok_or_else(|| SimError::Urdf(format!("URDF lacks the actuated joint `{name}`")))?;
        let j = groups[gi]
            .joint
            .ok_or_else(|| SimError::Urdf(format!("{name} is the root")))?;
        out.push(Axis {
            child: handles[gi],
            parent: handles[groups[gi].parent_group.unwrap_or(0)],
            axis_in_child: Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]).normalize(),
            prismatic: j.joint_type == urdf_rs::JointType::Prismatic,
            link_id: link_id(world, handles[gi])?,
        });
    }
    Ok(out)
}

/// Mimic joints as rapier couplings `q2 = coeff·q1 + offset`.
fn mimic_couplings(
    world: &PhysicsWorld,
    groups: &[Group<'_>],
    handles: &[RigidBodyHandle],
) -> SimResult<Vec<MultibodyDofCoupling>> {
    let mut couplings = Vec::new();
    for (gi, g) in groups.iter().enumerate() {
        let Some(m) = g.joint.and_then(|j| j.mimic.as_ref()) else {
            continue;
        };
        let src = groups
            .iter()
            .position(|s| s.joint.is_some_and(|j| j.name == m.joint))
            .ok_or_else(|| SimError::Urdf(format!("mimic source `{}` not found", m.joint)))?;
        // rapier's joint coordinates: linear x (0) slides a prismatic joint, angular x (3)
        // turns a revolute one
        let axis_of = |j: Option<&urdf_rs::Joint>| match j.map(|j| &j.joint_type) {
            Some(urdf_rs::JointType::Prismatic) => 0,
            _ => 3,
        };
        couplings.push(MultibodyDofCoupling {
            link1: link_id(world, handles[src])?,
            dof1: 0,
            axis1: axis_of(groups[src].joint),
            link2: link_id(world, handles[gi])?,
            dof2: 0,
            axis2: axis_of(g.joint),
            coeff: m.multiplier.unwrap_or(1.0),
            offset: m.offset.unwrap_or(0.0),
        });
    }
    Ok(couplings)
}

/// A revolute or prismatic multibody joint reproducing URDF's `child = parent · origin ·
/// Rot(axis, q)` (or `· Trans(axis · q)`): rapier turns about and slides along the joint
/// frame's x axis, so both frames carry the rotation taking x to the URDF axis.
fn movable_joint(
    parent_from_joint: &Isometry3<f64>,
    axis: &Vector3<f64>,
    j: &urdf_rs::Joint,
) -> SimResult<GenericJoint> {
    use urdf_rs::JointType as T;
    if !matches!(j.joint_type, T::Revolute | T::Continuous | T::Prismatic) {
        return Err(SimError::Urdf(format!(
            "joint `{}`: only revolute and prismatic joints are simulated",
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
    let limited = j.joint_type != T::Continuous && j.limit.lower < j.limit.upper;
    let limits = [j.limit.lower, j.limit.upper];
    let x = rapier3d_f64::math::Vector::X;
    let mut joint: GenericJoint = match j.joint_type {
        T::Prismatic => {
            let b = PrismaticJointBuilder::new(x).contacts_enabled(false);
            match limited {
                true => b.limits(limits).build().into(),
                false => b.build().into(),
            }
        }
        _ => {
            let b = RevoluteJointBuilder::new(x).contacts_enabled(false);
            match limited {
                true => b.limits(limits).build().into(),
                false => b.build().into(),
            }
        }
    };
    joint.set_local_frame1(pose_to_glam(&frame1));
    joint.set_local_frame2(pose_to_glam(&frame2));
    Ok(joint)
}
