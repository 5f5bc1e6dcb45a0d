//! One 2 ms control tick linearized: the arm observer, the hybrid controller and the plant.
//!
//! The tick's state `z` (per axis, `n` axes each, in this order):
//!
//! ```text
//! q, v, vp        the plant's angle, velocity and velocity one step before
//! wx, wy          the velocity pseudo-differentiator's (x_{k−1}, y_{k−1}) = (θ_{k−1}, θ̇_{k−1})
//! dx, dy          the DOB low-pass's (x_{k−1}, y_{k−1})
//! rx, ry          the RFOB low-pass's (x_{k−1}, y_{k−1})
//! tp              τ^ref_{k−1}, the torque the observers see
//! ```
//!
//! A tick is `observe` then `act`, exactly as `fgil_core::tick::ArmObserver` and the loop run
//! it (the network, when it runs, reads the observed state in between):
//!
//! ```text
//! observe:  θ_k = q_k
//!           θ̇_k = −d1·wy + n0·θ_k + n1·wx                          (pseudo-differentiator)
//!           xd = tp + g·J_n·θ̇_k,             yd = −c1·dy + m0·xd + m1·dx,   τ̂^dis = yd − g·J_n·θ̇_k
//!           xr = tp + g_r·J_n·θ̇_k − G·θ_k − f′·θ̇_k,  yr = (its low-pass),  τ̂^res = yr − g_r·J_n·θ̇_k
//! act:      τ = law(θ^cmd, θ̇^cmd, τ^cmd, θ_k, θ̇_k, τ̂^res, τ̂^dis)     (the 4-channel law; the
//!           locked joint's position loop); 0 on an axis saturated at the operating point
//!           [q⁺; v⁺; vp⁺] = Φ [q; v; vp] + Γ τ,  tp = τ
//! ```
//!
//! `G = ∂g/∂θ` is the gravity model's Jacobian (the RFOB subtracts `g(θ)`), `f′` the slope of
//! its friction model; the filters' coefficients are the blocks' own (built by the same
//! constructors). Encoder quantization is left out.

use crate::error::StabilityResult;
use crate::plant_model::PlantLinearization;
use fgil_core::blocks::{ArmParams, FirstOrderCoeffs, LowPass, PseudoDifferentiator};
use fgil_core::robot::Robot;
use fgil_core::tick::ObserverParams;
use nalgebra::DMatrix;

/// Blocks of the tick state, each `n` wide: `z[block * n + axis]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub enum Slot {
    /// Plant angle q [rad].
    Q = 0,
    /// Plant velocity v [rad/s].
    V,
    /// Plant velocity of the step before [rad/s] (the nib's force sees it, see
    /// [`crate::plant_model`]).
    Vp,
    /// Velocity filter input memory θ_{k−1} [rad].
    Wx,
    /// Velocity filter output θ̇_{k−1} [rad/s].
    Wy,
    /// DOB low-pass input memory [N·m].
    Dx,
    /// DOB low-pass output memory [N·m].
    Dy,
    /// RFOB low-pass input memory [N·m].
    Rx,
    /// RFOB low-pass output memory [N·m].
    Ry,
    /// Previous torque reference [N·m].
    Tp,
}

/// Number of [`Slot`]s.
pub const SLOTS: usize = 10;

/// The linear tick at one operating point: `z_mid = observe · z`, `z⁺ = act_z · z_mid + act_a · a`
/// with the command `a = [θ^cmd; θ̇^cmd; τ^cmd]` (3n, every axis).
#[derive(Debug, Clone)]
pub struct TickModel {
    /// `z → z_mid` (10n × 10n).
    pub observe: DMatrix<f64>,
    /// `z_mid → z⁺` with a zero command (10n × 10n).
    pub act_z: DMatrix<f64>,
    /// `a → z⁺` (10n × 3n).
    pub act_a: DMatrix<f64>,
    n: usize,
}

/// What the tick is linearized around, beyond the plant.
#[derive(Debug, Clone)]
pub struct TickPoint<'a> {
    /// Encoder angles θ* [rad].
    pub theta_rad: &'a [f64],
    /// Observed velocity θ̇* [rad/s] (where the friction model's slope is taken).
    pub omega_rad_s: &'a [f64],
    /// Axes whose torque was saturated at the operating point.
    pub saturated: &'a [bool],
}

/// Index of `slot` of `axis` in a tick state of `n` axes.
pub fn at(slot: Slot, axis: usize, n: usize) -> usize {
    slot as usize * n + axis
}

impl TickModel {
    /// Builds the tick from the observer's and controller's parameters, the robot model (its
    /// gravity, as the RFOB uses it) and the plant's linearization at the same point.
    pub fn new(
        obs: &ObserverParams,
        arm: &ArmParams,
        robot: &Robot,
        plant: &PlantLinearization,
        point: &TickPoint<'_>,
    ) -> StabilityResult<Self> {
        let n = arm.n_dof();
        let observe = observe_matrix(obs, robot, point)?;
        let (act_z, act_a) = act_matrices(obs, arm, plant, point)?;
        Ok(Self {
            observe,
            act_z,
            act_a,
            n,
        })
    }

    /// Axes.
    pub fn n_axes(&self) -> usize {
        self.n
    }

    /// The full tick with the command held: `z⁺ = F z + act_a · a`, `F = act_z · observe`.
    pub fn free(&self) -> DMatrix<f64> {
        &self.act_z * &self.observe
    }
}

/// Rows of `z_mid` giving the observed `(θ, θ̇, τ̂^res, τ̂^dis)` of `axis`: (slot, weight) sums.
pub fn observed_theta(axis: usize, n: usize) -> Vec<(usize, f64)> {
    vec![(at(Slot::Wx, axis, n), 1.0)]
}

/// `θ̇_k` of `axis` in `z_mid`.
pub fn observed_omega(axis: usize, n: usize) -> Vec<(usize, f64)> {
    vec![(at(Slot::Wy, axis, n), 1.0)]
}

/// `τ̂^res_k = ry − g·J_n·θ̇_k` of `axis` in `z_mid`.
pub fn observed_tau_res(obs: &ObserverParams, axis: usize, n: usize) -> Vec<(usize, f64)> {
    let gj = obs.rfob_cutoff_rad_s[axis] * obs.j_n_kgm2[axis];
    vec![(at(Slot::Ry, axis, n), 1.0), (at(Slot::Wy, axis, n), -gj)]
}

/// `τ̂^dis_k = dy − g·J_n·θ̇_k` of `axis` in `z_mid`.
pub fn observed_tau_dis(obs: &ObserverParams, axis: usize, n: usize) -> Vec<(usize, f64)> {
    let gj = obs.dob_cutoff_rad_s[axis] * obs.j_n_kgm2[axis];
    vec![(at(Slot::Dy, axis, n), 1.0), (at(Slot::Wy, axis, n), -gj)]
}

fn coeffs(
    obs: &ObserverParams,
) -> StabilityResult<(
    Vec<FirstOrderCoeffs>,
    Vec<FirstOrderCoeffs>,
    Vec<FirstOrderCoeffs>,
)> {
    let (dt, m) = (obs.dt_secs, obs.discretization);
    let vel = obs
        .velocity_cutoff_rad_s
        .iter()
        .map(|&g| Ok(PseudoDifferentiator::new(g, dt, m)?.section().coeffs()))
        .collect::<StabilityResult<Vec<_>>>()?;
    let lp = |cut: &[f64]| {
        cut.iter()
            .map(|&g| Ok(LowPass::new(g, dt, m)?.section().coeffs()))
            .collect::<StabilityResult<Vec<_>>>()
    };
    Ok((vel, lp(&obs.dob_cutoff_rad_s)?, lp(&obs.rfob_cutoff_rad_s)?))
}

/// `G = ∂g/∂θ` by central differences of the robot model's gravity torques.
fn gravity_jacobian(robot: &Robot, theta: &[f64]) -> StabilityResult<DMatrix<f64>> {
    const STEP_RAD: f64 = 1e-6;
    let n = theta.len();
    let mut g = DMatrix::zeros(n, n);
    let mut q = theta.to_vec();
    for j in 0..n {
        q[j] = theta[j] + STEP_RAD;
        let hi = robot.gravity_torques(&q)?;
        q[j] = theta[j] - STEP_RAD;
        let lo = robot.gravity_torques(&q)?;
        q[j] = theta[j];
        for i in 0..n {
            g[(i, j)] = (hi[i] - lo[i]) / (2.0 * STEP_RAD);
        }
    }
    Ok(g)
}

fn observe_matrix(
    obs: &ObserverParams,
    robot: &Robot,
    point: &TickPoint<'_>,
) -> StabilityResult<DMatrix<f64>> {
    let n = point.theta_rad.len();
    let (vel, dob, rfob) = coeffs(obs)?;
    let grav = gravity_jacobian(robot, point.theta_rad)?;
    let mut u = DMatrix::zeros(SLOTS * n, SLOTS * n);
    let z = |s: Slot, i: usize| at(s, i, n);
    for i in 0..n {
        for s in [Slot::Q, Slot::V, Slot::Vp, Slot::Tp] {
            u[(z(s, i), z(s, i))] = 1.0;
        }
        // θ_k = q_k; θ̇_k = −d1·wy + n0·q + n1·wx
        u[(z(Slot::Wx, i), z(Slot::Q, i))] = 1.0;
        let c = vel[i];
        let mut omega = vec![
            (z(Slot::Wy, i), -c.d1),
            (z(Slot::Q, i), c.n0),
            (z(Slot::Wx, i), c.n1),
        ];
        add_row(&mut u, z(Slot::Wy, i), &omega);
        // xd = tp + gJ·θ̇;  yd = −d1·dy + n0·xd + n1·dx
        let gj_d = obs.dob_cutoff_rad_s[i] * obs.j_n_kgm2[i];
        let mut xd: Vec<(usize, f64)> = scaled(&omega, gj_d);
        xd.push((z(Slot::Tp, i), 1.0));
        add_row(&mut u, z(Slot::Dx, i), &xd);
        low_pass_row(&mut u, z(Slot::Dy, i), z(Slot::Dx, i), &xd, dob[i]);
        // xr = tp + gJ·θ̇ − G·θ − f′·θ̇
        let gj_r = obs.rfob_cutoff_rad_s[i] * obs.j_n_kgm2[i];
        let slope = friction_slope(obs, i, point.omega_rad_s[i]);
        omega = scaled(&omega, gj_r - slope);
        omega.push((z(Slot::Tp, i), 1.0));
        for j in 0..n {
            omega.push((z(Slot::Q, j), -grav[(i, j)]));
        }
        add_row(&mut u, z(Slot::Rx, i), &omega);
        low_pass_row(&mut u, z(Slot::Ry, i), z(Slot::Rx, i), &omega, rfob[i]);
    }
    Ok(u)
}

/// Row `y = −d1·y_prev + n0·x + n1·x_prev` where `x` is a combination of `z` entries.
fn low_pass_row(
    u: &mut DMatrix<f64>,
    y: usize,
    x_prev: usize,
    x: &[(usize, f64)],
    c: FirstOrderCoeffs,
) {
    let mut row = scaled(x, c.n0);
    row.push((y, -c.d1));
    row.push((x_prev, c.n1));
    add_row(u, y, &row);
}

fn scaled(terms: &[(usize, f64)], k: f64) -> Vec<(usize, f64)> {
    terms.iter().map(|&(j, w)| (j, w * k)).collect()
}

fn add_row(m: &mut DMatrix<f64>, row: usize, terms: &[(usize, f64)]) {
    for &(j, w) in terms {
        m[(row, j)] += w;
    }
}

/// `∂τ_f/∂θ̇` of the RFOB's friction model at `omega` (central difference).
fn friction_slope(obs: &ObserverParams, i: usize, omega: f64) -> f64 {
    const STEP_RAD_S: f64 = 1e-6;
    let f = |w: f64| obs.friction.torque(i, w);
    (f(omega + STEP_RAD_S) - f(omega - STEP_RAD_S)) / (2.0 * STEP_RAD_S)
}

/// Sparse row terms: (column, weight).
type Terms = Vec<(usize, f64)>;

/// The law's torque row of `axis` over `z_mid` and the command (3n): `(z terms, a terms)`.
fn law_row(obs: &ObserverParams, arm: &ArmParams, i: usize, n: usize) -> (Terms, Terms) {
    let (jn, kp, kd) = (arm.j_n_kgm2[i], arm.kp_per_s2[i], arm.kd_per_s[i]);
    let mut zt = observed_tau_dis(obs, i, n);
    if arm.locked.is_some_and(|l| l.index == i) {
        zt.extend(scaled(&observed_theta(i, n), -jn * kp));
        zt.extend(scaled(&observed_omega(i, n), -jn * kd));
        return (zt, Vec::new());
    }
    zt.extend(scaled(&observed_theta(i, n), -0.5 * jn * kp));
    zt.extend(scaled(&observed_omega(i, n), -0.5 * jn * kd));
    zt.extend(scaled(&observed_tau_res(obs, i, n), -0.5 * arm.kf[i]));
    let at_ = vec![
        (i, 0.5 * jn * kp),
        (n + i, 0.5 * jn * kd),
        (2 * n + i, -0.5 * arm.kf[i]),
    ];
    (zt, at_)
}

fn act_matrices(
    obs: &ObserverParams,
    arm: &ArmParams,
    plant: &PlantLinearization,
    point: &TickPoint<'_>,
) -> StabilityResult<(DMatrix<f64>, DMatrix<f64>)> {
    let n = arm.n_dof();
    // τ = Lz z_mid + La a (zero rows where saturated)
    let mut lz = DMatrix::zeros(n, SLOTS * n);
    let mut la = DMatrix::zeros(n, 3 * n);
    for i in (0..n).filter(|&i| !point.saturated[i]) {
        let (zt, at_) = law_row(obs, arm, i, n);
        add_row(&mut lz, i, &zt);
        add_row(&mut la, i, &at_);
    }
    let (phi, gamma) = plant.discretize(obs.dt_secs)?;
    let mut az = DMatrix::identity(SLOTS * n, SLOTS * n);
    // q, v from the plant; tp = τ; the filters keep what observe wrote
    let qv = 3 * n; // q, v, v_prev
    let mut plant_rows = &gamma * &lz;
    let mut q_v = plant_rows.view_mut((0, 0), (qv, qv));
    q_v += &phi;
    az.view_mut((0, 0), (qv, SLOTS * n)).copy_from(&plant_rows);
    let tp = at(Slot::Tp, 0, n);
    az.view_mut((tp, 0), (n, SLOTS * n)).copy_from(&lz);
    let mut aa = DMatrix::zeros(SLOTS * n, 3 * n);
    aa.view_mut((0, 0), (qv, 3 * n)).copy_from(&(&gamma * &la));
    aa.view_mut((tp, 0), (n, 3 * n)).copy_from(&la);
    Ok((az, aa))
}
