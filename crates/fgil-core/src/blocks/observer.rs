//! Disturbance observer (DOB) and reaction force observer (RFOB), per joint.

use super::filter::{Discretization, LowPass};
use crate::error::{check_finite, CoreError, Result};

fn check_len(what: &'static str, expected: usize, got: usize) -> Result<()> {
    if expected == got {
        Ok(())
    } else {
        Err(CoreError::Shape {
            what,
            expected,
            got,
        })
    }
}

/// One low-pass per axis, after checking the per-axis parameters.
fn build_filters(
    block: &'static str,
    j_n: &[f64],
    cutoff_rad_s: &[f64],
    dt_secs: f64,
    method: Discretization,
) -> Result<Vec<LowPass>> {
    check_len("cutoff_rad_s", j_n.len(), cutoff_rad_s.len())?;
    if let Some(&j) = j_n.iter().find(|j| !(j.is_finite() && **j > 0.0)) {
        return Err(CoreError::InvalidParameter {
            block,
            name: "j_n_kgm2",
            value: j,
            why: "must be finite and > 0",
        });
    }
    cutoff_rad_s
        .iter()
        .map(|&g| LowPass::new(g, dt_secs, method))
        .collect()
}

/// Disturbance observer, per joint with nominal inertia `J_n` and cutoff `g`:
///
/// ```text
/// τ̂^dis = g/(s+g)·(τ^ref + g·J_n·θ̇) − g·J_n·θ̇      (= g/(s+g)·(τ^ref − J_n·s·θ̇))
/// x_k = τ^ref_{k−1} + g·J_n·θ̇_k,   y_k = LPF(x)_k,   τ̂^dis_k = y_k − g·J_n·θ̇_k
/// ```
///
/// `τ^ref_{k−1}` is the torque commanded at the previous tick (the one that acted on the plant
/// between the two samples); the low-pass is the [`Discretization`] given (Tustin by default).
/// Choosing `g`: the bandwidth of disturbance rejection. It is limited by the velocity noise
/// (`g·J_n·θ̇` amplifies it) and by unmodelled delay; the lab uses 15–20 rad/s at 500 Hz.
#[derive(Debug, Clone)]
pub struct Dob {
    j_n: Vec<f64>,
    g: Vec<f64>,
    filters: Vec<LowPass>,
    estimate: Vec<f64>,
}

impl Dob {
    /// One observer per axis; `j_n_kgm2` and `cutoff_rad_s` have one entry per axis.
    pub fn new(
        j_n_kgm2: &[f64],
        cutoff_rad_s: &[f64],
        dt_secs: f64,
        method: Discretization,
    ) -> Result<Self> {
        let filters = build_filters("Dob", j_n_kgm2, cutoff_rad_s, dt_secs, method)?;
        Ok(Self {
            j_n: j_n_kgm2.to_vec(),
            g: cutoff_rad_s.to_vec(),
            filters,
            estimate: vec![0.0; j_n_kgm2.len()],
        })
    }

    /// Number of axes.
    pub fn n_dof(&self) -> usize {
        self.j_n.len()
    }

    /// Updates from the previous torque reference [N·m] and the current velocity [rad/s].
    pub fn step(&mut self, tau_ref_prev_nm: &[f64], omega_rad_s: &[f64]) -> Result<&[f64]> {
        let n = self.n_dof();
        check_len("tau_ref_prev_nm", n, tau_ref_prev_nm.len())?;
        check_len("omega_rad_s", n, omega_rad_s.len())?;
        for i in 0..n {
            check_finite("Dob", "tau_ref_prev_nm", i, tau_ref_prev_nm[i])?;
            check_finite("Dob", "omega_rad_s", i, omega_rad_s[i])?;
        }
        for i in 0..n {
            let gjw = self.g[i] * self.j_n[i] * omega_rad_s[i];
            self.estimate[i] = self.filters[i].step_channel(tau_ref_prev_nm[i] + gjw, i)? - gjw;
        }
        Ok(&self.estimate)
    }

    /// Last estimate τ̂^dis [N·m].
    pub fn estimate(&self) -> &[f64] {
        &self.estimate
    }

    /// Clears the filters and the estimate.
    pub fn reset(&mut self) {
        self.filters.iter_mut().for_each(LowPass::reset);
        self.estimate.fill(0.0);
    }
}

/// Joint friction model `τ_f = D·θ̇ + F_c·tanh(θ̇/ω_s)` (viscous plus smoothed Coulomb).
#[derive(Debug, Clone, PartialEq)]
pub struct FrictionModel {
    /// Viscous coefficient D per axis [N·m·s/rad].
    pub viscous_nms_per_rad: Vec<f64>,
    /// Coulomb level F_c per axis [N·m].
    pub coulomb_nm: Vec<f64>,
    /// Velocity ω_s over which the Coulomb term changes sign [rad/s].
    pub coulomb_smoothing_rad_s: f64,
}

impl FrictionModel {
    /// Viscous only.
    pub fn viscous(d: &[f64]) -> Self {
        Self {
            viscous_nms_per_rad: d.to_vec(),
            coulomb_nm: vec![0.0; d.len()],
            coulomb_smoothing_rad_s: 0.01,
        }
    }

    /// Friction torque on axis `i` at velocity `omega` [N·m].
    #[inline]
    pub fn torque(&self, i: usize, omega: f64) -> f64 {
        self.viscous_nms_per_rad[i] * omega
            + self.coulomb_nm[i] * (omega / self.coulomb_smoothing_rad_s).tanh()
    }
}

/// Reaction force observer: the DOB with the robot's own gravity and friction removed.
///
/// ```text
/// τ̂^res = g/(s+g)·(τ^ref + g·J_n·θ̇ − g(θ) − τ_fric(θ̇)) − g·J_n·θ̇
/// ```
///
/// Sign convention (that of the DOB): the plant is `J_n θ̈ = τ^ref − τ^dis` with
/// `τ^dis = g(θ) + τ_fric(θ̇) + τ^res`, where `g(θ)` is the gravity *holding* torque (the `g(q)`
/// of `M q̈ + h + g(q) = τ`) and `τ^res` the load the environment puts on the joint.
/// The model terms go through the same low-pass as the DOB input (as in the lab's 2024 code),
/// so in free motion with an exact model the estimate is the filtered model error, ≈ 0.
#[derive(Debug, Clone)]
pub struct Rfob {
    j_n: Vec<f64>,
    g: Vec<f64>,
    friction: FrictionModel,
    filters: Vec<LowPass>,
    estimate: Vec<f64>,
}

impl Rfob {
    /// One observer per axis.
    pub fn new(
        j_n_kgm2: &[f64],
        cutoff_rad_s: &[f64],
        friction: FrictionModel,
        dt_secs: f64,
        method: Discretization,
    ) -> Result<Self> {
        let filters = build_filters("Rfob", j_n_kgm2, cutoff_rad_s, dt_secs, method)?;
        check_len(
            "viscous_nms_per_rad",
            j_n_kgm2.len(),
            friction.viscous_nms_per_rad.len(),
        )?;
        check_len("coulomb_nm", j_n_kgm2.len(), friction.coulomb_nm.len())?;
        Ok(Self {
            j_n: j_n_kgm2.to_vec(),
            g: cutoff_rad_s.to_vec(),
            friction,
            filters,
            estimate: vec![0.0; j_n_kgm2.len()],
        })
    }

    /// Number of axes.
    pub fn n_dof(&self) -> usize {
        self.j_n.len()
    }

    /// Updates from the previous torque reference, the current velocity and the gravity
    /// holding torque `g(q)` at the current angle (all per axis, SI).
    pub fn step(
        &mut self,
        tau_ref_prev_nm: &[f64],
        omega_rad_s: &[f64],
        gravity_hold_nm: &[f64],
    ) -> Result<&[f64]> {
        let n = self.n_dof();
        check_len("tau_ref_prev_nm", n, tau_ref_prev_nm.len())?;
        check_len("omega_rad_s", n, omega_rad_s.len())?;
        check_len("gravity_hold_nm", n, gravity_hold_nm.len())?;
        for i in 0..n {
            check_finite("Rfob", "tau_ref_prev_nm", i, tau_ref_prev_nm[i])?;
            check_finite("Rfob", "omega_rad_s", i, omega_rad_s[i])?;
            check_finite("Rfob", "gravity_hold_nm", i, gravity_hold_nm[i])?;
        }
        for i in 0..n {
            let w = omega_rad_s[i];
            let gjw = self.g[i] * self.j_n[i] * w;
            let model = gravity_hold_nm[i] + self.friction.torque(i, w);
            self.estimate[i] =
                self.filters[i].step_channel(tau_ref_prev_nm[i] + gjw - model, i)? - gjw;
        }
        Ok(&self.estimate)
    }

    /// Last estimate τ̂^res [N·m]: the torque the environment applies, with the sign of τ̂^dis.
    pub fn estimate(&self) -> &[f64] {
        &self.estimate
    }

    /// The friction model in use.
    pub fn friction(&self) -> &FrictionModel {
        &self.friction
    }

    /// Clears the filters and the estimate.
    pub fn reset(&mut self) {
        self.filters.iter_mut().for_each(LowPass::reset);
        self.estimate.fill(0.0);
    }
}

#[cfg(test)]
mod tests;
