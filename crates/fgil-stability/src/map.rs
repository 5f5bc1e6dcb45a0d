//! The spectral radius of the lifted loop along a run, over a grid of PID gains.

use crate::lifted::{spectral_radius, LiftedStep, PidForm};
use fgil_core::blocks::NnPidGains;
use rayon::prelude::*;

/// A step's loop counts as unstable above this spectral radius: growth of less than 0.1 % per
/// NN step (an e-folding time over 20 s, longer than any writing) is marginal. It keeps out the
/// eigenvalue 1 of an integral the network does not close (with Ki > 0, the gripper's: its
/// prediction is a held output and does not respond to its upper input).
pub const RHO_UNSTABLE: f64 = 1.001;

/// The frozen-time spectral radius at each NN step of a run, for one set of gains.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Trace {
    /// The gains (`None`: the network alone).
    pub gains: Option<[f64; 3]>,
    /// ρ(A_k) per analysed step.
    pub rho: Vec<f64>,
    /// The frequency of the largest eigenvalue per step [Hz].
    pub freq_hz: Vec<f64>,
}

/// One cell of the map: how unstable the frozen loop is along the run.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Cell {
    /// Kp [rad/rad].
    pub kp: f64,
    /// Ki [1/s].
    pub ki: f64,
    /// Kd [s].
    pub kd: f64,
    /// Largest ρ along the run.
    pub rho_max: f64,
    /// Median ρ along the run.
    pub rho_median: f64,
    /// Share of the steps with ρ > [`RHO_UNSTABLE`] (a step whose eigenvalues could not be
    /// computed counts as unstable).
    pub unstable_share: f64,
    /// The median frequency of the steps' largest eigenvalues [Hz] (over the unstable steps
    /// when there are any).
    pub freq_hz: f64,
    /// Steps whose eigenvalues could not be computed (a matrix not finite, a Schur form that
    /// did not converge); `rho_max` and `rho_median` are over the others.
    pub failed_steps: usize,
    /// Steps analysed.
    pub steps: usize,
}

impl Trace {
    /// The cell of these gains.
    pub fn cell(&self) -> Cell {
        let [kp, ki, kd] = self.gains.unwrap_or([0.0; 3]);
        let ok: Vec<(f64, f64)> = self
            .rho
            .iter()
            .zip(&self.freq_hz)
            .filter(|(r, _)| r.is_finite())
            .map(|(&r, &f)| (r, f))
            .collect();
        let failed_steps = self.rho.len() - ok.len();
        let unstable: Vec<f64> = ok
            .iter()
            .filter(|(r, _)| *r > RHO_UNSTABLE)
            .map(|(_, f)| *f)
            .collect();
        let all_freq: Vec<f64> = ok.iter().map(|(_, f)| *f).collect();
        let rho: Vec<f64> = ok.iter().map(|(r, _)| *r).collect();
        Cell {
            kp,
            ki,
            kd,
            rho_max: rho.iter().copied().fold(0.0, f64::max),
            rho_median: median(&rho),
            unstable_share: (unstable.len() + failed_steps) as f64 / self.rho.len().max(1) as f64,
            freq_hz: median(if unstable.is_empty() {
                &all_freq
            } else {
                &unstable
            }),
            failed_steps,
            steps: self.rho.len(),
        }
    }
}

/// The median (0 for no values).
pub fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let m = s.len() / 2;
    if s.len() % 2 == 1 {
        s[m]
    } else {
        0.5 * (s[m - 1] + s[m])
    }
}

/// ρ along the run for `pid` (`None`: the network alone). Steps in parallel.
pub fn trace(steps: &[LiftedStep], pid: Option<&PidForm>, dt_secs: f64) -> Trace {
    let (rho, freq_hz) = steps
        .par_iter()
        .map(|s| spectral_radius(&s.closed_loop(pid), dt_secs))
        .unzip();
    Trace {
        gains: pid.map(|p| [p.gains.kp_rad_per_rad, p.gains.ki_per_s, p.gains.kd_secs]),
        rho,
        freq_hz,
    }
}

/// Every combination of the gains (Kp fastest, then Kd, then Ki).
pub fn grid(kp: &[f64], ki: &[f64], kd: &[f64]) -> Vec<NnPidGains> {
    let mut out = Vec::with_capacity(kp.len() * ki.len() * kd.len());
    for &i in ki {
        for &d in kd {
            for &p in kp {
                out.push(NnPidGains::new(p, i, d));
            }
        }
    }
    out
}

/// The first gain along a line `(gain, value)` at which `value` exceeds `level`, interpolated
/// linearly between the last point below and the first above (the first gain if it starts
/// above).
pub fn onset(line: &[(f64, f64)], level: f64) -> Option<f64> {
    let first = line.iter().position(|&(_, v)| v > level)?;
    if first == 0 {
        return Some(line[0].0);
    }
    let ((g0, v0), (g1, v1)) = (line[first - 1], line[first]);
    Some(g0 + (level - v0) / (v1 - v0) * (g1 - g0))
}
