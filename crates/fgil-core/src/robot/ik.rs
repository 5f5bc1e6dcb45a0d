//! Inverse kinematics as quadratic programs solved by clarabel.
//!
//! One step of differential IK at joint angles `q` solves, over the active axes' change `Δq`,
//!
//! ```text
//! min  w_p‖J_p Δq − e_p‖² + w_o‖J_o Δq − e_o‖² + w_q‖q + Δq − q°‖² + λ‖Δq‖²
//! s.t. max(q_lo − q, −Δ_max) ≤ Δq ≤ min(q_hi − q, Δ_max)
//! ```
//!
//! with `e_p` the nib's position error, `e_o` its orientation error — the pen axis only
//! (`J_o = −[a]× J_ω`, `e_o = a* − a`: the spin about the pen is left to the posture term) or the
//! whole rotation (`J_o = J_ω`, `e_o = log(R* Rᵀ)`) — `q°` a posture, `Δ_max` the step's
//! largest change (a velocity limit times the period). Iterated to convergence it is a
//! position IK that never leaves the joint limits ([`DiffIk::solve`]).

use super::Robot;
use crate::error::{CoreError, Result};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, UnitQuaternion, Vector3};

/// What the nib's orientation should be.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Orientation {
    /// The tool-frame axis `tool` points along `world` (both unit): the pen axis; the spin
    /// about it is free.
    Axis {
        /// The axis in the tool frame.
        tool: Vector3<f64>,
        /// Where it should point, world frame.
        world: Vector3<f64>,
    },
    /// The whole rotation of the tool frame, world frame.
    Full(Rotation3<f64>),
}

/// The nib's goal at one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NibGoal {
    /// Position of the tool point, world [m].
    pub position_world_m: Vector3<f64>,
    /// Orientation.
    pub orientation: Orientation,
}

/// Weights and limits of the IK QP.
#[derive(Debug, Clone, PartialEq)]
pub struct IkParams {
    /// The axes the IK may move (the others keep their angle).
    pub active: Vec<usize>,
    /// Weight of the position error [1/m²].
    pub position_weight: f64,
    /// Weight of the orientation error [1/rad²].
    pub orientation_weight: f64,
    /// Weight of the distance to the posture [1/rad²].
    pub posture_weight: f64,
    /// Damping of the step [1/rad²] (keeps the QP strictly convex near singularities).
    pub damping: f64,
    /// Largest change of an axis in one step [rad].
    pub max_step_rad: f64,
}

impl IkParams {
    /// Weights for a nib goal in metres: 1 mm of position error costs as much as 0.01 rad of
    /// pen axis, 1 rad of posture as 0.1 mm; steps of at most `max_step_rad`.
    pub fn for_nib(active: Vec<usize>, max_step_rad: f64) -> Self {
        Self {
            active,
            position_weight: 1.0,
            orientation_weight: 1e-2,
            posture_weight: 1e-8,
            damping: 1e-10,
            max_step_rad,
        }
    }
}

/// The box-constrained convex QP `min ½xᵀPx + cᵀx  s.t. lo ≤ x ≤ hi` (`P` symmetric positive
/// semidefinite; its upper triangle is read).
///
/// When `P` is positive definite and its unconstrained minimum `−P⁻¹c` lies in the box, that
/// is the solution (the KKT conditions hold with every multiplier zero) and no iterative solve
/// is needed: the common case of an IK step far from the joint limits. Otherwise clarabel
/// solves it ([`solve_box_qp_clarabel`]).
pub fn solve_box_qp(p: &DMatrix<f64>, c: &[f64], lo: &[f64], hi: &[f64]) -> Result<Vec<f64>> {
    check_box_qp(p, c, lo, hi)?;
    let p_full = DMatrix::from_fn(p.nrows(), p.ncols(), |i, j| p[(i.min(j), i.max(j))]);
    if let Some(chol) = p_full.cholesky() {
        let x = chol.solve(&-DVector::from_column_slice(c));
        if x.iter()
            .zip(lo.iter().zip(hi))
            .all(|(v, (l, h))| (l..=h).contains(&v))
        {
            return Ok(x.as_slice().to_vec());
        }
    }
    solve_box_qp_clarabel(p, c, lo, hi)
}

/// The most variables [`solve_box_qp`] takes: it is for small QPs (an IK step has ≤ 8).
pub const MAX_QP_VARIABLES: usize = 100;

fn check_box_qp(p: &DMatrix<f64>, c: &[f64], lo: &[f64], hi: &[f64]) -> Result<()> {
    let n = c.len();
    if n == 0 || n > MAX_QP_VARIABLES {
        return Err(qp_err(&format!(
            "needs 1..={MAX_QP_VARIABLES} variables, got {n}"
        )));
    }
    if p.nrows() != n || p.ncols() != n || lo.len() != n || hi.len() != n {
        return Err(qp_err("needs P (n × n), c, lo and hi (n) of one n"));
    }
    for (what, v) in [("P", p.as_slice()), ("c", c), ("lo", lo), ("hi", hi)] {
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(qp_err(&format!("{what}[{i}] = {} is not finite", v[i])));
        }
    }
    if let Some(i) = (0..n).find(|&i| lo[i] > hi[i]) {
        return Err(qp_err(&format!(
            "lo[{i}] = {} > hi[{i}] = {}: needs lo ≤ hi",
            lo[i], hi[i]
        )));
    }
    Ok(())
}

/// Refuses a P that is not positive semidefinite.
fn check_convex(p: &DMatrix<f64>) -> Result<()> {
    let n = p.nrows();
    // Convex: the symmetric P the solver reads (its upper triangle) has no negative eigenvalue
    // beyond rounding. A concave QP's "solution" would be a maximum.
    let sym = DMatrix::from_fn(n, n, |i, j| p[(i.min(j), i.max(j))]);
    let min_eig = sym.clone().symmetric_eigenvalues().min();
    if min_eig < -1e-9 * sym.amax().max(1.0) {
        return Err(qp_err(&format!(
            "P is not positive semidefinite (smallest eigenvalue {min_eig:e})"
        )));
    }
    Ok(())
}

/// [`solve_box_qp`] by clarabel's interior-point method, always.
pub fn solve_box_qp_clarabel(
    p: &DMatrix<f64>,
    c: &[f64],
    lo: &[f64],
    hi: &[f64],
) -> Result<Vec<f64>> {
    check_box_qp(p, c, lo, hi)?;
    check_convex(p)?;
    clarabel_box_qp(p, c, lo, hi)
}

/// The checked QP by clarabel.
fn clarabel_box_qp(p: &DMatrix<f64>, c: &[f64], lo: &[f64], hi: &[f64]) -> Result<Vec<f64>> {
    let n = c.len();
    let mut colptr = vec![0];
    let (mut rowval, mut nzval) = (Vec::new(), Vec::new());
    for j in 0..n {
        for i in 0..=j {
            rowval.push(i);
            nzval.push(p[(i, j)]);
        }
        colptr.push(rowval.len());
    }
    let p_csc = CscMatrix::new(n, n, colptr, rowval, nzval);
    // x ≤ hi and −x ≤ −lo: A = [I; −I], b = [hi; −lo], A x + s = b, s ≥ 0.
    let a_csc = CscMatrix::new(
        2 * n,
        n,
        (0..=n).map(|j| 2 * j).collect(),
        (0..n).flat_map(|j| [j, n + j]).collect(),
        (0..n).flat_map(|_| [1.0, -1.0]).collect(),
    );
    let b: Vec<f64> = hi.iter().copied().chain(lo.iter().map(|l| -l)).collect();
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .build()
        .map_err(|e| qp_err(&format!("settings: {e}")))?;
    let cones = [SupportedConeT::NonnegativeConeT(2 * n)];
    let mut solver = DefaultSolver::new(&p_csc, c, &a_csc, &b, &cones, settings)
        .map_err(|e| qp_err(&format!("{e}")))?;
    solver.solve();
    match solver.solution.status {
        // An interior-point solution lies within ~1e-9 of the bounds it touches: clamp it
        // into the box so that a bound is never exceeded.
        SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(solver
            .solution
            .x
            .iter()
            .zip(lo.iter().zip(hi))
            .map(|(v, (l, h))| v.clamp(*l, *h))
            .collect()),
        s => Err(qp_err(&format!("clarabel stopped: {s:?}"))),
    }
}

fn qp_err(why: &str) -> CoreError {
    CoreError::Unreachable(format!("IK QP: {why}"))
}

/// Differential IK on one robot: [`DiffIk::step`] solves one QP of the module docs,
/// [`DiffIk::solve`] iterates it to a pose.
#[derive(Debug, Clone)]
pub struct DiffIk {
    params: IkParams,
    lower_rad: Vec<f64>,
    upper_rad: Vec<f64>,
}

impl DiffIk {
    /// The IK of `robot` (its URDF limits) with `params`.
    pub fn new(robot: &Robot, params: IkParams) -> Result<Self> {
        let n = robot.joints().len();
        if params.active.iter().any(|&a| a >= n) || params.active.is_empty() {
            return Err(CoreError::Shape {
                what: "IkParams::active (axis indices)",
                expected: n,
                got: params.active.iter().copied().max().unwrap_or(0) + 1,
            });
        }
        Ok(Self {
            lower_rad: robot.joints().iter().map(|j| j.lower).collect(),
            upper_rad: robot.joints().iter().map(|j| j.upper).collect(),
            params,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &IkParams {
        &self.params
    }

    /// One QP step from `q` toward `goal`, pulled toward `posture`: the new angles, and the
    /// position and orientation errors at `q` [m, rad].
    pub fn step(
        &self,
        robot: &Robot,
        q: &[f64],
        goal: &NibGoal,
        posture: &[f64],
    ) -> Result<(Vec<f64>, f64, f64)> {
        let pose = robot.forward_kinematics(q)?;
        let jac = robot.jacobian(q)?;
        let act = &self.params.active;
        let j_p = DMatrix::from_fn(3, act.len(), |r, c| jac[(r, act[c])]);
        let j_w = DMatrix::from_fn(3, act.len(), |r, c| jac[(3 + r, act[c])]);
        let e_p = goal.position_world_m - pose.translation.vector;
        // The orientation task, its error vector and its error angle [rad].
        let (j_o, e_o, e_o_rad) = match goal.orientation {
            Orientation::Axis { tool, world } => {
                let a = pose.rotation * tool;
                (-skew(&a) * &j_w, world - a, a.angle(&world))
            }
            Orientation::Full(r) => {
                let e = (UnitQuaternion::from_rotation_matrix(&r) * pose.rotation.inverse())
                    .scaled_axis();
                (j_w, e, e.norm())
            }
        };
        let e_p_m = e_p.norm();
        let w = &self.params;
        let ident = DMatrix::<f64>::identity(act.len(), act.len());
        let p_mat = (j_p.transpose() * &j_p * w.position_weight
            + j_o.transpose() * &j_o * w.orientation_weight
            + &ident * (w.posture_weight + w.damping))
            * 2.0;
        let e_p = DVector::from_column_slice(e_p.as_slice());
        let e_o = DVector::from_column_slice(e_o.as_slice());
        let to_posture = DVector::from_fn(act.len(), |c, _| q[act[c]] - posture[act[c]]);
        let c = (j_p.transpose() * e_p * w.position_weight
            + j_o.transpose() * e_o * w.orientation_weight
            - to_posture * w.posture_weight)
            * -2.0;
        let lo: Vec<f64> = act
            .iter()
            .map(|&a| (self.lower_rad[a] - q[a]).max(-w.max_step_rad).min(0.0))
            .collect();
        let hi: Vec<f64> = act
            .iter()
            .map(|&a| (self.upper_rad[a] - q[a]).min(w.max_step_rad).max(0.0))
            .collect();
        let dq = solve_box_qp(&p_mat, c.as_slice(), &lo, &hi)?;
        let mut next = q.to_vec();
        for (c, &a) in act.iter().enumerate() {
            next[a] = (q[a] + dq[c]).clamp(self.lower_rad[a], self.upper_rad[a]);
        }
        Ok((next, e_p_m, e_o_rad))
    }

    /// Angles that put the nib at `goal` (position within `tol_m`, orientation within
    /// `tol_rad`) starting from `seed` (damped steps, no posture pull); an error naming the goal when
    /// no angles within the limits reach it in `max_iter` steps.
    pub fn solve(
        &self,
        robot: &Robot,
        seed: &[f64],
        goal: &NibGoal,
        tol_m: f64,
        tol_rad: f64,
        max_iter: usize,
    ) -> Result<Vec<f64>> {
        let mut q = seed.to_vec();
        for _ in 0..max_iter {
            // The posture is the iterate itself: no pull away from the goal, only a damped step.
            let (next, e_p, e_o) = self.step(robot, &q, goal, &q)?;
            if e_p < tol_m && e_o < tol_rad {
                return Ok(q);
            }
            q = next;
        }
        let p = goal.position_world_m;
        Err(CoreError::Unreachable(format!(
            "no joint angles within the limits put the nib at ({:.3}, {:.3}, {:.3}) m with the \
             asked orientation",
            p.x, p.y, p.z
        )))
    }
}

fn skew(v: &Vector3<f64>) -> DMatrix<f64> {
    let m = Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0);
    DMatrix::from_fn(3, 3, |r, c| m[(r, c)])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A diagonal QP's solution is the clamped unconstrained minimum, `clamp(−c/p)`.
    #[test]
    fn a_diagonal_box_qp_is_the_clamped_minimum() {
        let p = DMatrix::from_diagonal(&DVector::from_vec(vec![2.0, 1.0, 4.0]));
        let c = [-4.0, 3.0, 1.0]; // unconstrained: (2, −3, −0.25)
        let x = solve_box_qp(&p, &c, &[-1.0, -1.0, -1.0], &[1.0, 1.0, 1.0]).unwrap();
        for (got, want) in x.iter().zip([1.0, -1.0, -0.25]) {
            assert!((got - want).abs() < 1e-6, "{x:?}");
        }
        assert!(solve_box_qp(&p, &c, &[1.0; 3], &[0.0; 3]).is_err());
    }

    /// The IK reaches a pose the forward kinematics produced, pen axis and full rotation, and
    /// names a goal out of reach.
    #[test]
    fn the_ik_reaches_a_reachable_pose_and_refuses_an_unreachable_one() {
        let robot = crate::robot::Profile::default_ref().robot().unwrap();
        let want = [
            0.1,
            -0.4,
            0.0,
            -2.0,
            0.1,
            -0.7,
            0.05,
            crate::robot::Profile::default_ref().grip_position(),
        ];
        let pose = robot.forward_kinematics(&want).unwrap();
        let seed = crate::robot::Profile::default_ref().ik_seed_rad();
        let ik = DiffIk::new(
            &robot,
            IkParams::for_nib(
                crate::robot::Profile::default_ref().nib_axes().to_vec(),
                0.2,
            ),
        )
        .unwrap();
        let tool = Vector3::z();
        for orientation in [
            Orientation::Full(pose.rotation.to_rotation_matrix()),
            Orientation::Axis {
                tool,
                world: pose.rotation * tool,
            },
        ] {
            let goal = NibGoal {
                position_world_m: pose.translation.vector,
                orientation,
            };
            let q = ik.solve(&robot, &seed, &goal, 1e-7, 1e-6, 200).unwrap();
            let got = robot.forward_kinematics(&q).unwrap();
            assert!((got.translation.vector - pose.translation.vector).norm() < 1e-7);
            assert_eq!(
                q[crate::robot::Profile::default_ref().locked()[0].0],
                0.0,
                "the twist joint is not active"
            );
        }
        let far = NibGoal {
            position_world_m: Vector3::new(2.0, 0.0, 0.3),
            orientation: Orientation::Full(pose.rotation.to_rotation_matrix()),
        };
        let e = ik.solve(&robot, &seed, &far, 1e-7, 1e-6, 100).unwrap_err();
        assert!(e.to_string().contains("(2.000, 0.000, 0.300) m"), "{e}");
    }
}
