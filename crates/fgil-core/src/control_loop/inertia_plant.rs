//! A model plant without a physics engine: every axis of every arm a rigid inertia with
//! viscous damping, for tests, benchmarks and examples of the loop.

use super::plant::{Plant, Tick};
use crate::error::CoreError;

/// Each axis `i` of each arm: `ω ← (1 − c·T)ω + T·τ_i/J_i`, `θ ← θ + T·ω` per tick of period
/// `T` (explicit Euler; `τ` saturated at `tau_max_nm`). The angles read back are exact (no
/// encoder). State is allocated at construction; a tick allocates nothing.
#[derive(Debug, Clone)]
pub struct InertiaPlant {
    inertia_kgm2: Vec<f64>,
    damping_per_s: f64,
    tau_max_nm: f64,
    dt_secs: f64,
    /// Per arm: angles and velocities, `n_axes` each.
    theta_rad: Vec<Vec<f64>>,
    omega_rad_s: Vec<Vec<f64>>,
}

impl InertiaPlant {
    /// `arms` arms starting at rest at `theta0_rad`, axes of inertia `inertia_kgm2`.
    pub fn new(arms: usize, theta0_rad: &[f64], inertia_kgm2: &[f64], dt_secs: f64) -> Self {
        Self {
            inertia_kgm2: inertia_kgm2.to_vec(),
            damping_per_s: 5.0,
            tau_max_nm: 10.0,
            dt_secs,
            theta_rad: vec![theta0_rad.to_vec(); arms],
            omega_rad_s: vec![vec![0.0; theta0_rad.len()]; arms],
        }
    }

    fn arm_index(&self, arm: usize) -> Result<usize, CoreError> {
        if arm < self.theta_rad.len() {
            Ok(arm)
        } else {
            Err(CoreError::Shape {
                what: "InertiaPlant arm",
                expected: self.theta_rad.len(),
                got: arm + 1,
            })
        }
    }
}

impl Plant for InertiaPlant {
    type Error = CoreError;

    fn read(&mut self, arm: usize, _: Tick, theta_rad: &mut [f64]) -> Result<(), CoreError> {
        let a = self.arm_index(arm)?;
        theta_rad.copy_from_slice(&self.theta_rad[a]);
        Ok(())
    }

    fn write(&mut self, arm: usize, _: Tick, tau_ref_nm: &[f64]) -> Result<(), CoreError> {
        let a = self.arm_index(arm)?;
        let (t, c) = (self.dt_secs, self.damping_per_s);
        for (i, w) in self.omega_rad_s[a].iter_mut().enumerate() {
            let tau = tau_ref_nm[i].clamp(-self.tau_max_nm, self.tau_max_nm);
            *w = (1.0 - c * t) * *w + t * tau / self.inertia_kgm2[i];
        }
        Ok(())
    }

    fn advance(&mut self, _: Tick) -> Result<(), CoreError> {
        for (theta, omega) in self.theta_rad.iter_mut().zip(&self.omega_rad_s) {
            for (q, w) in theta.iter_mut().zip(omega) {
                *q += self.dt_secs * w;
            }
        }
        Ok(())
    }
}
