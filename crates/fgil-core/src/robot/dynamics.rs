//! Forward kinematics, geometric Jacobian and recursive Newton–Euler, allocation-free given
//! a [`Workspace`].

use super::{Motion, Robot};
use crate::error::{check_finite, CoreError, Result};
use nalgebra::{DMatrix, Isometry3, Vector3};

/// Scratch buffers for one robot, sized at construction: the `*_into` methods do not allocate.
#[derive(Debug, Clone)]
pub struct Workspace {
    pub(super) world_from_body: Vec<Isometry3<f64>>,
    axis_world: Vec<Vector3<f64>>,
    pub(super) q_body: Vec<f64>,
    qd_body: Vec<f64>,
    qdd_body: Vec<f64>,
    omega: Vec<Vector3<f64>>,
    alpha: Vec<Vector3<f64>>,
    acc: Vec<Vector3<f64>>,
    force: Vec<Vector3<f64>>,
    moment: Vec<Vector3<f64>>,
    zeros: Vec<f64>,
}

impl Robot {
    /// Scratch buffers for this robot.
    pub fn workspace(&self) -> Workspace {
        let n = self.bodies.len();
        let v = vec![Vector3::zeros(); n];
        Workspace {
            world_from_body: vec![Isometry3::identity(); n],
            axis_world: v.clone(),
            q_body: vec![0.0; n],
            qd_body: vec![0.0; n],
            qdd_body: vec![0.0; n],
            omega: v.clone(),
            alpha: v.clone(),
            acc: v.clone(),
            force: v.clone(),
            moment: v,
            zeros: vec![0.0; self.n_dof()],
        }
    }

    pub(super) fn check_coordinates(&self, what: &'static str, q: &[f64]) -> Result<()> {
        if q.len() != self.n_dof() {
            return Err(CoreError::Shape {
                what,
                expected: self.n_dof(),
                got: q.len(),
            });
        }
        q.iter()
            .enumerate()
            .try_for_each(|(i, &v)| check_finite("Robot", what, i, v))
    }

    /// Body coordinates from generalized ones (mimic joints expanded); `offset` applies to q only.
    pub(super) fn expand(&self, q: &[f64], out: &mut [f64], with_offset: bool) {
        for (b, o) in self.bodies.iter().zip(out.iter_mut()) {
            *o = b.drive.map_or(0.0, |d| {
                d.multiplier * q[d.dof] + if with_offset { d.offset } else { 0.0 }
            });
        }
    }

    /// Poses of every body and world-frame joint axes for `q`.
    fn place(&self, q: &[f64], ws: &mut Workspace) {
        self.expand(q, &mut ws.q_body, true);
        for (i, b) in self.bodies.iter().enumerate() {
            let world_from_parent = b
                .parent
                .map_or(Isometry3::identity(), |p| ws.world_from_body[p]);
            let world_from_joint = world_from_parent * b.parent_from_joint;
            ws.axis_world[i] = world_from_joint.rotation * b.axis;
            let joint_from_body = b.motion.at(&b.axis, ws.q_body[i]);
            ws.world_from_body[i] = world_from_joint * joint_from_body;
        }
    }

    /// Pose of the tool point in the root frame, `world_from_tool`.
    pub fn forward_kinematics_into(&self, q: &[f64], ws: &mut Workspace) -> Result<Isometry3<f64>> {
        self.check_coordinates("q", q)?;
        self.place(q, ws);
        Ok(ws.world_from_body[self.tool_body])
    }

    /// Geometric Jacobian of the tool point, 6 × n_dof, rows `[v; ω]` in root-frame axes
    /// (Pinocchio's `LOCAL_WORLD_ALIGNED`). `jac` must already be 6 × n_dof.
    pub fn jacobian_into(
        &self,
        q: &[f64],
        ws: &mut Workspace,
        jac: &mut DMatrix<f64>,
    ) -> Result<()> {
        self.check_coordinates("q", q)?;
        if jac.shape() != (6, self.n_dof()) {
            return Err(CoreError::Shape {
                what: "jacobian rows × cols",
                expected: 6 * self.n_dof(),
                got: jac.len(),
            });
        }
        self.place(q, ws);
        jac.fill(0.0);
        let p_tool = ws.world_from_body[self.tool_body].translation.vector;
        let mut body = Some(self.tool_body);
        while let Some(i) = body {
            let b = &self.bodies[i];
            if let Some(d) = b.drive {
                let z = ws.axis_world[i];
                let (v, w) = match b.motion {
                    Motion::Revolute => (
                        z.cross(&(p_tool - ws.world_from_body[i].translation.vector)),
                        z,
                    ),
                    Motion::Prismatic => (z, Vector3::zeros()),
                    Motion::Fixed => unreachable!("fixed joints have no drive"),
                };
                for r in 0..3 {
                    jac[(r, d.dof)] += d.multiplier * v[r];
                    jac[(r + 3, d.dof)] += d.multiplier * w[r];
                }
            }
            body = b.parent;
        }
        Ok(())
    }

    /// Inverse dynamics `τ = M(q)q̈ + h(q, q̇) + g(q)` by recursive Newton–Euler, written to `tau`.
    pub fn rnea_into(
        &self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        ws: &mut Workspace,
        tau: &mut [f64],
    ) -> Result<()> {
        self.check_coordinates("q", q)?;
        self.check_coordinates("qd", qd)?;
        self.check_coordinates("qdd", qdd)?;
        if tau.len() != self.n_dof() {
            return Err(CoreError::Shape {
                what: "tau",
                expected: self.n_dof(),
                got: tau.len(),
            });
        }
        self.place(q, ws);
        self.expand(qd, &mut ws.qd_body, false);
        self.expand(qdd, &mut ws.qdd_body, false);
        // Forward pass: velocities and accelerations of each body origin, gravity as a base
        // acceleration of −g.
        for (i, b) in self.bodies.iter().enumerate() {
            let o_i = ws.world_from_body[i].translation.vector;
            let (w_p, a_p, acc_p, o_p) = match b.parent {
                None => (Vector3::zeros(), Vector3::zeros(), -self.gravity, o_i),
                Some(p) => (
                    ws.omega[p],
                    ws.alpha[p],
                    ws.acc[p],
                    ws.world_from_body[p].translation.vector,
                ),
            };
            let r = o_i - o_p;
            let mut acc = acc_p + a_p.cross(&r) + w_p.cross(&w_p.cross(&r));
            let (z, qd_i, qdd_i) = (ws.axis_world[i], ws.qd_body[i], ws.qdd_body[i]);
            let (w, a) = match b.motion {
                Motion::Revolute => (w_p + z * qd_i, a_p + z * qdd_i + w_p.cross(&(z * qd_i))),
                Motion::Prismatic => {
                    acc += z * qdd_i + 2.0 * w_p.cross(&(z * qd_i));
                    (w_p, a_p)
                }
                Motion::Fixed => (w_p, a_p),
            };
            ws.omega[i] = w;
            ws.alpha[i] = a;
            ws.acc[i] = acc;
            // Newton–Euler of the body about its origin.
            let rot = ws.world_from_body[i].rotation.to_rotation_matrix();
            let c = rot * b.com_in_body;
            let inertia = rot.matrix() * b.inertia_in_body * rot.matrix().transpose();
            let acc_com = acc + a.cross(&c) + w.cross(&w.cross(&c));
            let f = b.mass_kg * acc_com;
            ws.force[i] = f;
            ws.moment[i] = inertia * a + w.cross(&(inertia * w)) + c.cross(&f);
        }
        // Backward pass: accumulate each subtree's wrench at its joint, project on the axis.
        tau.fill(0.0);
        for i in (0..self.bodies.len()).rev() {
            let b = &self.bodies[i];
            let (f, n) = (ws.force[i], ws.moment[i]);
            if let Some(d) = b.drive {
                let z = ws.axis_world[i];
                let generalized = match b.motion {
                    Motion::Revolute => z.dot(&n),
                    Motion::Prismatic => z.dot(&f),
                    Motion::Fixed => 0.0,
                };
                tau[d.dof] += d.multiplier * generalized;
            }
            if let Some(p) = b.parent {
                let r = ws.world_from_body[i].translation.vector
                    - ws.world_from_body[p].translation.vector;
                ws.force[p] += f;
                ws.moment[p] += n + r.cross(&f);
            }
        }
        Ok(())
    }

    /// Gravity holding torques `g(q)` (RNEA with q̇ = q̈ = 0), written to `tau`.
    pub fn gravity_torques_into(
        &self,
        q: &[f64],
        ws: &mut Workspace,
        tau: &mut [f64],
    ) -> Result<()> {
        let zeros = std::mem::take(&mut ws.zeros);
        let out = self.rnea_into(q, &zeros, &zeros, ws, tau);
        ws.zeros = zeros;
        out
    }

    /// [`forward_kinematics_into`](Self::forward_kinematics_into) with its own workspace.
    pub fn forward_kinematics(&self, q: &[f64]) -> Result<Isometry3<f64>> {
        self.forward_kinematics_into(q, &mut self.workspace())
    }

    /// [`jacobian_into`](Self::jacobian_into) with its own workspace and output.
    pub fn jacobian(&self, q: &[f64]) -> Result<DMatrix<f64>> {
        let mut jac = DMatrix::zeros(6, self.n_dof());
        self.jacobian_into(q, &mut self.workspace(), &mut jac)?;
        Ok(jac)
    }

    /// [`gravity_torques_into`](Self::gravity_torques_into) with its own workspace and output.
    pub fn gravity_torques(&self, q: &[f64]) -> Result<Vec<f64>> {
        let mut tau = vec![0.0; self.n_dof()];
        self.gravity_torques_into(q, &mut self.workspace(), &mut tau)?;
        Ok(tau)
    }
}
