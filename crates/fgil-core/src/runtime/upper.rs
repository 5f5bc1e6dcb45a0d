//! The upper layer: chunks of future NN-step points `θ_{k0+1..k0+S}, θ̇_{k0+1..k0+S}`.

use crate::error::{check_finite, CoreError, Result};

/// Anything that can serve the lower layer's future trajectory: a direct-teaching record, a
/// planner, a Python model. Called at NN rate every `S` steps, inside the NN tick: an upper
/// layer for hardware must fill a chunk without allocating or blocking (e.g. copy from a buffer
/// another thread fills); the Python upper layer of `fgil.sim.run(upper_layer=…)` takes the GIL
/// and allocates, which is fine in simulation (its tick timing then includes Python).
pub trait UpperLayer {
    /// Axes of every point.
    fn n_dof(&self) -> usize;
    /// Writes the `S = theta_rad.len() / n_dof` points after NN step `k0` (row-major,
    /// point `i` is NN step `k0 + 1 + i`).
    fn chunk(&mut self, k0: u64, theta_rad: &mut [f64], omega_rad_s: &mut [f64]) -> Result<()>;
}

/// A recorded trajectory at NN rate (e.g. a direct-teaching log resampled to 20 ms); past its
/// end the last point is held with zero velocity.
#[derive(Debug, Clone)]
pub struct RecordedUpper {
    n: usize,
    theta: Vec<f64>,
    omega: Vec<f64>,
}

impl RecordedUpper {
    /// `theta_rad` and `omega_rad_s` are `T × n_dof`, row-major, one row per NN step.
    pub fn new(n_dof: usize, theta_rad: Vec<f64>, omega_rad_s: Vec<f64>) -> Result<Self> {
        if n_dof == 0 || theta_rad.is_empty() || theta_rad.len() % n_dof != 0 {
            return Err(CoreError::Shape {
                what: "recorded upper layer (T × n_dof)",
                expected: n_dof.max(1),
                got: theta_rad.len(),
            });
        }
        if omega_rad_s.len() != theta_rad.len() {
            return Err(CoreError::Shape {
                what: "recorded upper-layer velocities",
                expected: theta_rad.len(),
                got: omega_rad_s.len(),
            });
        }
        for (i, &v) in theta_rad.iter().chain(&omega_rad_s).enumerate() {
            check_finite("RecordedUpper", "trajectory", i % n_dof, v)?;
        }
        Ok(Self {
            n: n_dof,
            theta: theta_rad,
            omega: omega_rad_s,
        })
    }

    /// Number of NN steps recorded.
    pub fn steps(&self) -> u64 {
        (self.theta.len() / self.n) as u64
    }

    /// The point of NN step `k` (held past the end).
    pub fn point(&self, k: u64) -> (&[f64], &[f64], bool) {
        let last = self.steps() - 1;
        let i = k.min(last) as usize * self.n;
        (
            &self.theta[i..i + self.n],
            &self.omega[i..i + self.n],
            k > last,
        )
    }
}

impl UpperLayer for RecordedUpper {
    fn n_dof(&self) -> usize {
        self.n
    }

    fn chunk(&mut self, k0: u64, theta_rad: &mut [f64], omega_rad_s: &mut [f64]) -> Result<()> {
        let n = self.n;
        for (i, (t, w)) in theta_rad
            .chunks_exact_mut(n)
            .zip(omega_rad_s.chunks_exact_mut(n))
            .enumerate()
        {
            let (pt, pw, past_end) = self.point(k0 + 1 + i as u64);
            t.copy_from_slice(pt);
            if past_end {
                w.fill(0.0);
            } else {
                w.copy_from_slice(pw);
            }
        }
        Ok(())
    }
}
