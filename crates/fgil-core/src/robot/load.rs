//! Building a [`Robot`] from URDF text (urdf-rs).

use super::{urdf_checks, Body, Drive, JointInfo, Motion, Robot, STANDARD_GRAVITY};
use crate::error::{CoreError, Result};
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::path::Path;

fn urdf_err(source_name: &str, message: impl Into<String>) -> CoreError {
    CoreError::Urdf {
        source_name: source_name.to_string(),
        message: message.into(),
    }
}

/// Plausibility bounds of a URDF's numbers: a finite value beyond them (e.g. a mass of 1e308)
/// would reach the dynamics as inf or NaN, so the file is refused where it is read.
const MAX_OFFSET_M: f64 = 10.0;
const MAX_LINK_MASS_KG: f64 = 1.0e3;
const MAX_LINK_INERTIA_KG_M2: f64 = 1.0e3;
/// An angle in an origin, a joint limit [rad or m] or a mimic offset: any robot's are within a
/// few turns (1e308 passed as finite and turned the dynamics to NaN).
const MAX_ANGLE_RAD: f64 = 100.0;
/// A joint's effort [N·m or N], speed [rad/s or m/s], damping and friction.
const MAX_JOINT_RATING: f64 = 1.0e6;
/// A mimic joint's multiplier (1e308 gave gravity torques of -4e304 N·m).
const MAX_MIMIC_MULTIPLIER: f64 = 100.0;

/// The pose of an `<origin>`, refused unless finite and within [`MAX_OFFSET_M`].
fn pose(p: &urdf_rs::Pose, what: &str, source: &str) -> Result<Isometry3<f64>> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, yaw] = p.rpy.0;
    let offset_ok = [x, y, z].iter().all(|v| v.abs() <= MAX_OFFSET_M);
    if !(offset_ok && [r, pi, yaw].iter().all(|v| v.abs() <= MAX_ANGLE_RAD)) {
        return Err(urdf_err(
            source,
            format!(
                "{what} has origin xyz {:?} rpy {:?}: must be finite, within ±{MAX_OFFSET_M} m \
                 and ±{MAX_ANGLE_RAD} rad",
                p.xyz.0, p.rpy.0
            ),
        ));
    }
    Ok(Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, yaw),
    ))
}

impl Robot {
    /// Loads a URDF file; `tool_link` names the link whose origin is the tool point.
    pub fn from_urdf_file(path: impl AsRef<Path>, tool_link: &str) -> Result<Self> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let bytes = crate::input::read_bounded(path, crate::input::MAX_URDF_BYTES)
            .map_err(|e| urdf_err(&name, format!("cannot read: {e}")))?;
        let text = String::from_utf8(bytes)
            .map_err(|e| urdf_err(&name, format!("not UTF-8 text: {e}")))?;
        Self::from_urdf_str_named(&text, tool_link, &name)
    }

    /// Parses URDF text.
    pub fn from_urdf_str(text: &str, tool_link: &str) -> Result<Self> {
        Self::from_urdf_str_named(text, tool_link, "<string>")
    }

    /// Checks that the actuated joints are exactly `names`, in order.
    pub fn require_joints(&self, names: &[&str]) -> Result<()> {
        let have: Vec<&str> = self.joints.iter().map(|j| j.name.as_str()).collect();
        if let Some(missing) = names.iter().find(|n| !have.contains(n)) {
            return Err(urdf_err(
                &self.name,
                format!("lacks the joint '{missing}' (actuated joints: {have:?})"),
            ));
        }
        if have != names {
            return Err(urdf_err(
                &self.name,
                format!("actuated joints are {have:?}, expected {names:?} in that order"),
            ));
        }
        Ok(())
    }

    fn from_urdf_str_named(text: &str, tool_link: &str, source: &str) -> Result<Self> {
        if urdf_checks::xml_depth(text, urdf_checks::MAX_XML_DEPTH) > urdf_checks::MAX_XML_DEPTH {
            return Err(urdf_err(
                source,
                format!(
                    "nests elements deeper than {} levels: not a robot description",
                    urdf_checks::MAX_XML_DEPTH
                ),
            ));
        }
        let urdf = urdf_rs::read_from_string(text)
            .map_err(|e| urdf_err(source, format!("does not parse: {e}")))?;
        let tree = Tree::of(&urdf, source)?;
        let order = tree.depth_first(&urdf, source)?;
        let (joints, dof_of_joint) = actuated_joints(&tree, &order, source)?;
        let mut bodies = Vec::with_capacity(order.len());
        for (link_name, parent) in &order {
            let (parent_from_joint, axis, motion, drive) = match tree.joint_of_child.get(link_name)
            {
                None => (Isometry3::identity(), Vector3::zeros(), Motion::Fixed, None),
                Some(j) => joint_parts(j, &dof_of_joint, source)?,
            };
            let (mass_kg, com_in_body, inertia_in_body) =
                link_inertia(tree.links[link_name], link_name, source)?;
            bodies.push(Body {
                link_name: link_name.to_string(),
                parent: *parent,
                parent_from_joint,
                axis,
                motion,
                drive,
                mass_kg,
                com_in_body,
                inertia_in_body,
            });
        }
        if let Some(link) = urdf_checks::massless_moving_body(&bodies) {
            return Err(urdf_err(
                source,
                format!(
                    "link '{link}' moves with its joint but it and every link it carries have \
                     no mass: the mass matrix would be singular"
                ),
            ));
        }
        let Some(tool_body) = bodies.iter().position(|b| b.link_name == tool_link) else {
            let names: Vec<&str> = bodies.iter().map(|b| b.link_name.as_str()).collect();
            return Err(urdf_err(
                source,
                format!("has no tool link '{tool_link}' (links: {names:?})"),
            ));
        };
        Ok(Robot {
            name: if source == "<string>" {
                urdf.name.clone()
            } else {
                source.to_string()
            },
            bodies,
            joints,
            tool_body,
            gravity: Vector3::new(0.0, 0.0, -STANDARD_GRAVITY),
        })
    }
}

/// The URDF's links and joints as a tree: each link's joint to its parent, each link's
/// joints to its children; every joint's links checked to exist, every link's parent unique.
struct Tree<'a> {
    links: HashMap<&'a str, &'a urdf_rs::Link>,
    joint_of_child: HashMap<&'a str, &'a urdf_rs::Joint>,
    children: HashMap<&'a str, Vec<&'a urdf_rs::Joint>>,
}

impl<'a> Tree<'a> {
    fn of(urdf: &'a urdf_rs::Robot, source: &str) -> Result<Self> {
        let links: HashMap<&str, &urdf_rs::Link> =
            urdf.links.iter().map(|l| (l.name.as_str(), l)).collect();
        let mut joint_of_child: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
        let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
        for j in &urdf.joints {
            for end in [&j.parent.link, &j.child.link] {
                if !links.contains_key(end.as_str()) {
                    return Err(urdf_err(
                        source,
                        format!("joint '{}' refers to the unknown link '{end}'", j.name),
                    ));
                }
            }
            if joint_of_child.insert(j.child.link.as_str(), j).is_some() {
                return Err(urdf_err(
                    source,
                    format!("link '{}' has two parent joints", j.child.link),
                ));
            }
            children.entry(j.parent.link.as_str()).or_default().push(j);
        }
        Ok(Self {
            links,
            joint_of_child,
            children,
        })
    }

    /// Every link depth-first from the one root, children in declaration order (as Pinocchio
    /// does), with its parent's index in that order.
    fn depth_first(
        &self,
        urdf: &'a urdf_rs::Robot,
        source: &str,
    ) -> Result<Vec<(&'a str, Option<usize>)>> {
        let roots: Vec<&str> = urdf
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|n| !self.joint_of_child.contains_key(n))
            .collect();
        let [root] = roots[..] else {
            return Err(urdf_err(
                source,
                format!("needs exactly one root link, found {roots:?}"),
            ));
        };
        let mut order: Vec<(&str, Option<usize>)> = Vec::new();
        let mut stack = vec![(root, None)];
        while let Some((link, parent)) = stack.pop() {
            let index = order.len();
            order.push((link, parent));
            if let Some(js) = self.children.get(link) {
                stack.extend(
                    js.iter()
                        .rev()
                        .map(|j| (j.child.link.as_str(), Some(index))),
                );
            }
        }
        if order.len() != urdf.links.len() {
            return Err(urdf_err(
                source,
                "the joints do not connect every link to the root (cycle?)",
            ));
        }
        Ok(order)
    }
}

/// The actuated joints (movable, not mimics) in tree order, and each one's coordinate index.
fn actuated_joints<'a>(
    tree: &Tree<'a>,
    order: &[(&'a str, Option<usize>)],
    source: &str,
) -> Result<(Vec<JointInfo>, HashMap<&'a str, usize>)> {
    let mut joints = Vec::new();
    let mut dof_of_joint: HashMap<&str, usize> = HashMap::new();
    for (link, _) in order {
        let Some(j) = tree.joint_of_child.get(link) else {
            continue;
        };
        let movable = matches!(
            j.joint_type,
            urdf_rs::JointType::Revolute
                | urdf_rs::JointType::Continuous
                | urdf_rs::JointType::Prismatic
        );
        if movable && j.mimic.is_none() {
            dof_of_joint.insert(j.name.as_str(), joints.len());
            joints.push(joint_info(j, source)?);
        }
    }
    Ok((joints, dof_of_joint))
}

fn joint_info(j: &urdf_rs::Joint, source: &str) -> Result<JointInfo> {
    let (damping, friction) = j
        .dynamics
        .as_ref()
        .map_or((0.0, 0.0), |d| (d.damping, d.friction));
    let continuous = j.joint_type == urdf_rs::JointType::Continuous;
    // NaN fails too (issue 13: lower > upper was accepted).
    let ordered = j
        .limit
        .lower
        .partial_cmp(&j.limit.upper)
        .is_some_and(|o| o.is_le());
    if !continuous && !ordered {
        return Err(urdf_err(
            source,
            format!(
                "joint '{}': lower limit {} exceeds upper limit {}",
                j.name, j.limit.lower, j.limit.upper
            ),
        ));
    }
    let ratings = [j.limit.effort, j.limit.velocity, damping, friction];
    let ratings_ok = ratings.iter().all(|v| (0.0..=MAX_JOINT_RATING).contains(v));
    let range_ok = continuous
        || [j.limit.lower, j.limit.upper]
            .iter()
            .all(|v| v.abs() <= MAX_ANGLE_RAD);
    if !(ratings_ok && range_ok) {
        return Err(urdf_err(
            source,
            format!(
                "joint '{}': limits lower {} upper {} (within ±{MAX_ANGLE_RAD}; a joint without \
                 position limits is `continuous`), effort {} velocity {} damping {damping} \
                 friction {friction} (in [0, {MAX_JOINT_RATING:e}]): must be finite and in range",
                j.name, j.limit.lower, j.limit.upper, j.limit.effort, j.limit.velocity
            ),
        ));
    }
    let (lower, upper) = if continuous {
        (f64::NEG_INFINITY, f64::INFINITY)
    } else {
        (j.limit.lower, j.limit.upper)
    };
    Ok(JointInfo {
        name: j.name.clone(),
        lower,
        upper,
        effort: j.limit.effort,
        velocity: j.limit.velocity,
        damping,
        friction,
        prismatic: j.joint_type == urdf_rs::JointType::Prismatic,
    })
}

/// A link's mass [kg], centre of mass and inertia about it in the link frame, checked to be
/// plausible.
fn link_inertia(
    link: &urdf_rs::Link,
    link_name: &str,
    source: &str,
) -> Result<(f64, Vector3<f64>, Matrix3<f64>)> {
    let inertial = &link.inertial;
    let frame = pose(
        &inertial.origin,
        &format!("link '{link_name}' inertial"),
        source,
    )?;
    let i = &inertial.inertia;
    let inertia = Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    let rot = frame.rotation.to_rotation_matrix();
    let mass = inertial.mass.value;
    let inertia_ok = inertia.iter().all(|v| v.abs() <= MAX_LINK_INERTIA_KG_M2);
    if !((0.0..=MAX_LINK_MASS_KG).contains(&mass) && inertia_ok) {
        return Err(urdf_err(
            source,
            format!(
                "link '{link_name}' has mass {mass} kg and inertia entries up to \
                 {:e} kg·m²: must be finite, in [0, {MAX_LINK_MASS_KG}] kg and within \
                 ±{MAX_LINK_INERTIA_KG_M2} kg·m²",
                inertia.amax()
            ),
        ));
    }
    if let Some(problem) = urdf_checks::inertia_problem(&inertia) {
        return Err(urdf_err(
            source,
            format!("link '{link_name}' has an inertia that no rigid body has: {problem}"),
        ));
    }
    Ok((
        mass,
        frame.translation.vector,
        rot.matrix() * inertia * rot.matrix().transpose(),
    ))
}

type JointParts = (Isometry3<f64>, Vector3<f64>, Motion, Option<Drive>);

fn joint_parts(
    j: &urdf_rs::Joint,
    dof_of_joint: &HashMap<&str, usize>,
    source: &str,
) -> Result<JointParts> {
    use urdf_rs::JointType as T;
    let motion = match j.joint_type {
        T::Fixed => Motion::Fixed,
        T::Revolute | T::Continuous => Motion::Revolute,
        T::Prismatic => Motion::Prismatic,
        ref other => {
            return Err(urdf_err(
                source,
                format!(
                    "joint '{}' has type {other:?}, which the model does not support",
                    j.name
                ),
            ))
        }
    };
    let axis = Vector3::from(j.axis.xyz.0);
    let drive = if motion == Motion::Fixed {
        None
    } else {
        let norm = axis.norm();
        if !(norm.is_finite() && (norm - 1.0).abs() <= urdf_checks::AXIS_LENGTH_TOLERANCE) {
            return Err(urdf_err(
                source,
                format!(
                    "joint '{}' has axis {:?} of length {norm}: must be a unit vector",
                    j.name, j.axis.xyz.0
                ),
            ));
        }
        Some(match &j.mimic {
            None => Drive {
                dof: dof_of_joint[j.name.as_str()],
                multiplier: 1.0,
                offset: 0.0,
            },
            Some(m) => {
                let Some(&dof) = dof_of_joint.get(m.joint.as_str()) else {
                    return Err(urdf_err(
                        source,
                        format!(
                            "joint '{}' mimics '{}', which is not an actuated joint",
                            j.name, m.joint
                        ),
                    ));
                };
                let (multiplier, offset) = (m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0));
                if !(multiplier.abs() <= MAX_MIMIC_MULTIPLIER && offset.abs() <= MAX_ANGLE_RAD) {
                    return Err(urdf_err(
                        source,
                        format!(
                            "joint '{}' has mimic multiplier {multiplier} and offset {offset}: \
                             must be finite, within ±{MAX_MIMIC_MULTIPLIER} and ±{MAX_ANGLE_RAD}",
                            j.name
                        ),
                    ));
                }
                Drive {
                    dof,
                    multiplier,
                    offset,
                }
            }
        })
    };
    let unit_axis = if motion == Motion::Fixed {
        Vector3::zeros()
    } else {
        axis.normalize()
    };
    let origin = pose(&j.origin, &format!("joint '{}'", j.name), source)?;
    Ok((origin, unit_axis, motion, drive))
}
