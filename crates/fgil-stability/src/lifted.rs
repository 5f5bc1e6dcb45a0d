//! The closed loop at the network's rate: ten linear ticks, the network's Jacobian and the PID.
//!
//! At NN step `k` (tick `10k`) the loop observes, the runtime runs the PID and the network and
//! holds the command for ten ticks (`fgil_core::runtime`). With the upper layer's targets held
//! (they are exogenous), the perturbation `X = [z; u_{k−1}; u̇_{k−1}; θ̂_k; θ̂̇_k; (I_{k−1}; e_{k−1})]`
//! (`z`: the tick's state, `SLOTS·n` = 80 for the CRANE-X7; 108 states, 122 with the integral)
//! evolves as
//!
//! ```text
//! s_k   = C·z_k                                    (θ, θ̇, τ̂^res of the learned axes, observed)
//! e_k   = −θ̂_k                                     (eq. 1, causal: the target is held)
//! I_k   = I_{k−1} + (T/2)(e_k + e_{k−1})
//! u_k   = Kp·e_k − Kd·θ̂̇_k + Ki·I_k,       u̇_k = −d1·u̇_{k−1} + n0·u_k + n1·u_{k−1}
//! [ŝ_{k+1}; a_k] = J_s·s_k + J_u·[u_k; u̇_k]       (the MLP's Jacobian at the run's input)
//! z_{k+1} = F¹⁰·z_k + (Σ_{j<10} Fʲ)·B·a_k          (the tick with the command held)
//! ```
//!
//! `J`'s rows of `θ^cmd` are zero on an axis clamped inside its joint limits at the operating
//! point. With `Ki = 0` the integral does not act and its two states are left out (they would
//! add an eigenvalue 1 that no input or output sees).

use crate::tick_model::{observed_omega, observed_tau_res, observed_theta, TickModel, SLOTS};
use fgil_core::blocks::{FirstOrderCoeffs, NnPidGains};
use fgil_core::tick::ObserverParams;
use nalgebra::{DMatrix, DVector};

/// The gain-independent part of one NN step's linearization.
#[derive(Debug, Clone)]
pub struct LiftedStep {
    /// `C`: the network's observed state from `z_k` (3d × 10n).
    pub observe: DMatrix<f64>,
    /// `F¹⁰` (10n × 10n).
    pub free: DMatrix<f64>,
    /// `(Σ_{j<10} Fʲ)·B` on the learned axes' command `[θ^cmd; θ̇^cmd; τ^cmd]` (10n × 3d).
    pub from_command: DMatrix<f64>,
    /// `∂[ŝ; a]/∂s` (6d × 3d).
    pub net_state: DMatrix<f64>,
    /// `∂[ŝ; a]/∂[θ^upper; θ̇^upper]` (6d × 2d).
    pub net_upper: DMatrix<f64>,
}

/// The PID's discrete form at the network's rate.
#[derive(Debug, Clone, Copy)]
pub struct PidForm {
    /// Gains.
    pub gains: NnPidGains,
    /// What it compares the target with: the prediction (eq. 1) or the measured state.
    pub feedback: fgil_core::runtime::PidFeedback,
    /// NN period T [s].
    pub dt_secs: f64,
    /// The pseudo-derivative of `u`.
    pub derivative: FirstOrderCoeffs,
}

impl LiftedStep {
    /// From the tick at this step, the network's Jacobian `jac` (6d × 5d, physical units, at
    /// the run's input) and which learned axes had their angle command clamped.
    pub fn new(
        tick: &TickModel,
        obs: &ObserverParams,
        learned: &[usize],
        ticks_per_step: usize,
        jac: &DMatrix<f64>,
        clamped: &[bool],
    ) -> Self {
        let (n, d) = (tick.n_axes(), learned.len());
        let f = tick.free();
        let mut mid_rows = DMatrix::zeros(3 * d, SLOTS * n);
        for (j, &a) in learned.iter().enumerate() {
            for (block, terms) in [
                observed_theta(a, n),
                observed_omega(a, n),
                observed_tau_res(obs, a, n),
            ]
            .into_iter()
            .enumerate()
            {
                for (col, w) in terms {
                    mid_rows[(block * d + j, col)] += w;
                }
            }
        }
        let mut b = DMatrix::zeros(SLOTS * n, 3 * d);
        for (j, &a) in learned.iter().enumerate() {
            for block in 0..3 {
                b.set_column(block * d + j, &tick.act_a.column(block * n + a));
            }
        }
        let (mut power, mut sum) = (
            DMatrix::identity(SLOTS * n, SLOTS * n),
            DMatrix::zeros(SLOTS * n, SLOTS * n),
        );
        for _ in 0..ticks_per_step {
            sum += &power;
            power = &f * &power;
        }
        let mut net = jac.clone();
        for (j, _) in clamped.iter().enumerate().filter(|(_, &c)| c) {
            net.row_mut(3 * d + j).fill(0.0);
        }
        Self {
            observe: mid_rows * &tick.observe,
            free: power,
            from_command: sum * b,
            net_state: net.columns(0, 3 * d).into_owned(),
            net_upper: net.columns(3 * d, 2 * d).into_owned(),
        }
    }

    /// The same step with the plant cut out of the network's loop (its observed state and the
    /// command's effect zeroed): what is left is the loop the PID closes through the
    /// network's own prediction, `θ̂ → e → u → θ^upper → θ̂`. The plant's modes stay, decoupled.
    pub fn prediction_loop_only(&self) -> Self {
        let mut s = self.clone();
        s.observe.fill(0.0);
        s.from_command.fill(0.0);
        s
    }

    /// Learned axes.
    pub fn n_learned(&self) -> usize {
        self.observe.nrows() / 3
    }

    /// The closed-loop matrix `A` with `X_{k+1} = A·X_k` under `pid` (`None`: the network alone).
    pub fn closed_loop(&self, pid: Option<&PidForm>) -> DMatrix<f64> {
        let nz = self.free.nrows();
        let d = self.n_learned();
        let integral = pid.is_some_and(|p| p.gains.ki_per_s != 0.0);
        let dim = nz + 4 * d + if integral { 2 * d } else { 0 };
        let mut a = DMatrix::zeros(dim, dim);
        let mut x = DVector::zeros(dim);
        for c in 0..dim {
            x.fill(0.0);
            x[c] = 1.0;
            a.set_column(c, &self.apply(&x, pid, integral));
        }
        a
    }

    /// One NN step of the perturbation (the module's equations).
    fn apply(&self, x: &DVector<f64>, pid: Option<&PidForm>, integral: bool) -> DVector<f64> {
        let nz = self.free.nrows();
        let d = self.n_learned();
        let z = x.rows(0, nz);
        let block = |i: usize| x.rows(nz + i * d, d).into_owned();
        let (u_prev, ud_prev, p_theta, p_omega) = (block(0), block(1), block(2), block(3));
        let mut out = DVector::zeros(x.len());
        let mut u = DVector::zeros(d);
        let mut ud = DVector::zeros(d);
        let s = &self.observe * z;
        if let Some(p) = pid {
            let g = p.gains;
            // the target is held: the error is minus what is compared with it
            let (seen_theta, seen_omega) = match p.feedback {
                fgil_core::runtime::PidFeedback::Prediction => (p_theta, p_omega),
                fgil_core::runtime::PidFeedback::Measured => {
                    (s.rows(0, d).into_owned(), s.rows(d, d).into_owned())
                }
            };
            let e = -&seen_theta;
            u = &e * g.kp_rad_per_rad - &seen_omega * g.kd_secs;
            if integral {
                let (i_prev, e_prev) = (block(4), block(5));
                let i_now = i_prev + (&e + e_prev) * (p.dt_secs / 2.0);
                u += &i_now * g.ki_per_s;
                out.rows_mut(nz + 4 * d, d).copy_from(&i_now);
                out.rows_mut(nz + 5 * d, d).copy_from(&e);
            }
            let c = p.derivative;
            ud = &u * c.n0 + &u_prev * c.n1 - &ud_prev * c.d1;
        }
        let mut upper = DVector::zeros(2 * d);
        upper.rows_mut(0, d).copy_from(&u);
        upper.rows_mut(d, d).copy_from(&ud);
        let y = &self.net_state * s + &self.net_upper * upper;
        let z_next = &self.free * z + &self.from_command * y.rows(3 * d, 3 * d);
        out.rows_mut(0, nz).copy_from(&z_next);
        out.rows_mut(nz, d).copy_from(&u);
        out.rows_mut(nz + d, d).copy_from(&ud);
        out.rows_mut(nz + 2 * d, 2 * d).copy_from(&y.rows(0, 2 * d));
        out
    }
}

/// The largest eigenvalue modulus of `a` and the frequency of that eigenvalue [Hz] at the
/// sample period `dt_secs` (0 for a positive real eigenvalue, `1/(2T)` for a negative one:
/// a sign flip every step); NaN for a matrix that is not finite or whose real Schur form does
/// not converge (nalgebra's `complex_eigenvalues` would iterate for ever).
pub fn spectral_radius(a: &DMatrix<f64>, dt_secs: f64) -> (f64, f64) {
    const MAX_SCHUR_ITERATIONS: usize = 100_000;
    const SCHUR_EPS: f64 = 1e-12;
    if !a.iter().all(|x| x.is_finite()) {
        return (f64::NAN, f64::NAN);
    }
    let mut b = a.clone();
    balance(&mut b);
    let Some(schur) = nalgebra::linalg::Schur::try_new(b, SCHUR_EPS, MAX_SCHUR_ITERATIONS) else {
        return (f64::NAN, f64::NAN);
    };
    let eig = schur.complex_eigenvalues();
    let top = eig
        .iter()
        .max_by(|x, y| x.norm().total_cmp(&y.norm()))
        .copied()
        .unwrap_or_default();
    let freq = top.im.atan2(top.re).abs() / (2.0 * std::f64::consts::PI * dt_secs);
    (top.norm(), freq)
}

/// Balances `a` in place by a diagonal similarity `D⁻¹ A D` (powers of 2, so exact), equalizing
/// each row's and column's off-diagonal norms (Parlett and Reinsch, 1969, as LAPACK's `gebal`
/// without permutation). The state mixes radians, rad/s and N·m, so `A`'s entries span many
/// orders of magnitude; unbalanced, the QR iteration of the Schur form does not converge.
pub fn balance(a: &mut DMatrix<f64>) {
    const RADIX: f64 = 2.0;
    const MAX_SWEEPS: usize = 100;
    let n = a.nrows();
    let mut converged = false;
    for _ in 0..MAX_SWEEPS {
        if converged {
            break;
        }
        converged = true;
        for i in 0..n {
            let (mut c, mut r) = (0.0, 0.0);
            for j in (0..n).filter(|&j| j != i) {
                c += a[(j, i)].abs();
                r += a[(i, j)].abs();
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let (mut f, s) = (1.0, c + r);
            let (mut c, mut g) = (c, r / RADIX);
            while c < g {
                f *= RADIX;
                c *= RADIX * RADIX;
            }
            g = r * RADIX;
            while c > g {
                f /= RADIX;
                c /= RADIX * RADIX;
            }
            if (c + r / f) / f < 0.95 * s {
                converged = false;
                a.row_mut(i).scale_mut(1.0 / f);
                a.column_mut(i).scale_mut(f);
            }
        }
    }
}

#[cfg(test)]
mod tests;
