//! The simulated arm linearized at one operating point.
//!
//! The plant of the simulator is the robot model's rigid-body dynamics with the rotor inertia
//! (armature `J_a`), viscous friction `D` and the nib's contact force `f_nib` (the simulator's
//! own [`fgil_sim::board::nib_contact`], applied at the nib):
//!
//! ```text
//! M(q) q̈ + h(q, q̇) + g(q) + J_a q̈ + D q̇ = τ + J_v(q)ᵀ f_nib(p(q), J_v(q) q̇, a(q))
//! δq̈ = M̄⁻¹ (δτ − K δq − C δq̇)
//! M̄ = M(q) + J_a,   K = ∂r/∂q,   C = ∂r/∂q̇,   r = RNEA(q, q̇, q̈) + D q̇ − J_vᵀ f_nib
//! ```
//!
//! `M` is built from RNEA columns (`RNEA(q, 0, e_j) − RNEA(q, 0, 0)`, exact); `K` and `C` by
//! central differences of `r` (smooth functions of f64, step 1e-6). Coulomb friction has zero
//! slope away from zero velocity and is left out (a joint that sticks is not linear).
//! Discretized as the simulator integrates: semi-implicit Euler, rapier's joint damping `D`
//! implicit, the nib's force from the state before the step — and its velocity from the step
//! before that: the simulator reads the nib's velocity off the link's rigid body, which rapier
//! updates one step behind the multibody's joint velocities (measured: the point velocity is
//! 9/10 of `J_v q̇` after ten steps of constant acceleration). With `C_r` the rigid body's
//! velocity terms and `C_c` the nib's damping and friction:
//!
//! ```text
//! (M̄ + T·D) v⁺ = M̄ v + T (δτ − K q − C_r v − C_c v_prev),    q⁺ = q + T v⁺
//! ```
//!
//! (`tests/linearization.rs` checks this against rapier: pressing, the nib's friction near
//! rest is a stiff damper, μN/(2 mm/s) = 150 N·s/m, and its one-step delay matters.)

use crate::error::{StabilityError, StabilityResult};
use fgil_core::robot::Robot;
use fgil_sim::board::{nib_contact, BoardParams};
use fgil_sim::plant::PlantParams;
use nalgebra::{DMatrix, DVector, Vector3};

/// Central-difference step on angles [rad] and velocities [rad/s].
const FD_STEP: f64 = 1e-6;

/// The arm, its actuator terms and the board, for linearization.
#[derive(Debug, Clone)]
pub struct PlantModel {
    robot: Robot,
    armature_kgm2: Vec<f64>,
    viscous_nms_per_rad: Vec<f64>,
    board: BoardParams,
}

/// `δq̈ = M̄⁻¹ (δτ − K δq − C δq̇)` at one operating point.
#[derive(Debug, Clone)]
pub struct PlantLinearization {
    /// `M̄ = M(q) + J_a` [kg·m²].
    pub mass: DMatrix<f64>,
    /// `K = ∂r/∂q` [N·m/rad] (gravity, contact stiffness, velocity-product terms).
    pub stiffness: DMatrix<f64>,
    /// `∂r/∂q̇` of the rigid body alone [N·m·s/rad] (Coriolis and centrifugal terms).
    pub damping: DMatrix<f64>,
    /// `−∂(J_vᵀ f_nib)/∂q̇` [N·m·s/rad]: the nib's damping and friction, which the simulator
    /// computes from the velocity of the step before (see the module docs).
    pub contact_damping: DMatrix<f64>,
    /// The joints' viscous friction `D` [N·m·s/rad]: rapier's joint damping, implicit.
    pub joint_damping: DMatrix<f64>,
}

impl PlantModel {
    /// The simulated CRANE-X7 plant over `board`.
    pub fn new(robot: Robot, plant: &PlantParams, board: BoardParams) -> StabilityResult<Self> {
        let n = robot.n_dof();
        if plant.armature_kgm2.len() != n || plant.viscous_nms_per_rad.len() != n {
            return Err(StabilityError::Config(format!(
                "plant parameters for {} axes, the robot has {n}",
                plant.armature_kgm2.len()
            )));
        }
        Ok(Self {
            robot,
            armature_kgm2: plant.armature_kgm2.clone(),
            viscous_nms_per_rad: plant.viscous_nms_per_rad.clone(),
            board,
        })
    }

    /// The robot model.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The board the nib touches.
    pub fn board(&self) -> &BoardParams {
        &self.board
    }

    /// Moves the board so that the model's nib at `q` is `depth_m` below its surface (the
    /// depth the simulator logged: the encoder angles miss the nib height by up to ~1 mm).
    pub fn place_board(&mut self, q: &[f64], depth_m: f64) -> StabilityResult<()> {
        let z = self.robot.forward_kinematics(q)?.translation.vector.z;
        self.board.base_z_m = z + depth_m - self.board.height_m;
        Ok(())
    }

    /// Linearizes at `(q, q̇, q̈)`.
    pub fn linearize(
        &self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
    ) -> StabilityResult<PlantLinearization> {
        let n = self.robot.n_dof();
        let mut stiffness = DMatrix::zeros(n, n);
        let mut damping = DMatrix::zeros(n, n);
        let mut contact_damping = DMatrix::zeros(n, n);
        let (mut qp, mut qdp) = (q.to_vec(), qd.to_vec());
        let rigid = |q: &[f64], qd: &[f64]| self.rigid_body(q, qd, qdd);
        let contact = |q: &[f64], qd: &[f64]| self.contact_torques(q, qd).map(|t| -t);
        for j in 0..n {
            qp[j] = q[j] + FD_STEP;
            let hi = rigid(&qp, qd)? + contact(&qp, qd)?;
            qp[j] = q[j] - FD_STEP;
            let lo = rigid(&qp, qd)? + contact(&qp, qd)?;
            qp[j] = q[j];
            stiffness.set_column(j, &((hi - lo) / (2.0 * FD_STEP)));
            qdp[j] = qd[j] + FD_STEP;
            let (hi_r, hi_c) = (rigid(q, &qdp)?, contact(q, &qdp)?);
            qdp[j] = qd[j] - FD_STEP;
            let (lo_r, lo_c) = (rigid(q, &qdp)?, contact(q, &qdp)?);
            qdp[j] = qd[j];
            damping.set_column(j, &((hi_r - lo_r) / (2.0 * FD_STEP)));
            contact_damping.set_column(j, &((hi_c - lo_c) / (2.0 * FD_STEP)));
        }
        Ok(PlantLinearization {
            mass: self.mass_matrix(q)?,
            stiffness,
            damping,
            contact_damping,
            joint_damping: DMatrix::from_diagonal(&DVector::from_column_slice(
                &self.viscous_nms_per_rad,
            )),
        })
    }

    /// `M(q) + J_a` from RNEA columns.
    pub fn mass_matrix(&self, q: &[f64]) -> StabilityResult<DMatrix<f64>> {
        let n = self.robot.n_dof();
        let zero = vec![0.0; n];
        let mut ws = self.robot.workspace();
        let mut bias = vec![0.0; n];
        self.robot.rnea_into(q, &zero, &zero, &mut ws, &mut bias)?;
        let mut m = DMatrix::zeros(n, n);
        let (mut e, mut tau) = (vec![0.0; n], vec![0.0; n]);
        for j in 0..n {
            e[j] = 1.0;
            self.robot.rnea_into(q, &zero, &e, &mut ws, &mut tau)?;
            e[j] = 0.0;
            for i in 0..n {
                m[(i, j)] = tau[i] - bias[i];
            }
            m[(j, j)] += self.armature_kgm2[j];
        }
        Ok(m)
    }

    /// `RNEA(q, q̇, q̈)` [N·m] (the joints' viscous friction is apart: rapier's, implicit).
    fn rigid_body(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> StabilityResult<DVector<f64>> {
        let mut ws = self.robot.workspace();
        let mut tau = vec![0.0; self.robot.n_dof()];
        self.robot.rnea_into(q, qd, qdd, &mut ws, &mut tau)?;
        Ok(DVector::from_vec(tau))
    }

    /// `J_vᵀ f_nib`: the joint torques of the board's force on the nib [N·m].
    pub fn contact_torques(&self, q: &[f64], qd: &[f64]) -> StabilityResult<DVector<f64>> {
        let pose = self.robot.forward_kinematics(q)?;
        let jac = self.robot.jacobian(q)?;
        let jv = jac.rows(0, 3);
        let v = jv * DVector::from_column_slice(qd);
        let axis = pose.rotation * Vector3::z();
        let c = nib_contact(
            &self.board,
            &pose.translation.vector,
            &Vector3::new(v[0], v[1], v[2]),
            &axis,
        );
        let f = DVector::from_column_slice(c.force_world_n.as_slice());
        Ok(jv.transpose() * f)
    }
}

impl PlantLinearization {
    /// One simulator step of `T` seconds on the plant state `[q; v; v_prev]` (3n):
    /// `x⁺ = Φ x + Γ δτ` (the module's equations).
    pub fn discretize(&self, dt_secs: f64) -> StabilityResult<(DMatrix<f64>, DMatrix<f64>)> {
        let n = self.mass.nrows();
        let inv = (&self.mass + &self.joint_damping * dt_secs)
            .try_inverse()
            .ok_or_else(|| {
                StabilityError::Config("the linearized mass matrix is singular".into())
            })?;
        // v⁺ = inv·(M̄ v − T(C v + C_c v_prev + K q − δτ))
        let v_q = -(&inv * &self.stiffness) * dt_secs;
        let v_v = &inv * (&self.mass - &self.damping * dt_secs);
        let v_vp = -(&inv * &self.contact_damping) * dt_secs;
        let v_tau = &inv * dt_secs;
        let mut phi = DMatrix::zeros(3 * n, 3 * n);
        let mut gamma = DMatrix::zeros(3 * n, n);
        for (col, block) in [(0, &v_q), (n, &v_v), (2 * n, &v_vp)] {
            phi.view_mut((n, col), (n, n)).copy_from(block);
            // q⁺ = q + T v⁺
            phi.view_mut((0, col), (n, n)).copy_from(&(block * dt_secs));
        }
        let mut q_q = phi.view_mut((0, 0), (n, n));
        q_q += DMatrix::<f64>::identity(n, n);
        phi.view_mut((2 * n, n), (n, n))
            .copy_from(&DMatrix::<f64>::identity(n, n));
        gamma
            .view_mut((0, 0), (n, n))
            .copy_from(&(&v_tau * dt_secs));
        gamma.view_mut((n, 0), (n, n)).copy_from(&v_tau);
        Ok((phi, gamma))
    }
}
