//! The operating points of a run: what the loop looked like at each NN step, from its log.
//!
//! At NN step `k` (tick `10k`): the follower's observed angles, velocities and reaction
//! torques, its acceleration (the observed velocity differenced over ±5 ticks), the network's
//! input as the runtime built it (the observed state of the learned axes and the logged
//! upper-layer input, PID correction included), which axes were saturated, and how deep the
//! nib was in the board (ground truth). The linearization is taken around these.

use crate::error::{StabilityError, StabilityResult};
use fgil_log::read::Trial;

/// The loop at one NN step.
#[derive(Debug, Clone, PartialEq)]
pub struct OperatingPoint {
    /// NN step index.
    pub nn_step: usize,
    /// Its time [s].
    pub t_secs: f64,
    /// Observed angles, every axis [rad].
    pub theta_rad: Vec<f64>,
    /// Observed velocities [rad/s].
    pub omega_rad_s: Vec<f64>,
    /// Accelerations [rad/s²].
    pub accel_rad_s2: Vec<f64>,
    /// The network's input (5 × learned DOF, physical units).
    pub net_input: Vec<f64>,
    /// Axes whose torque reference was at its limit.
    pub saturated: Vec<bool>,
    /// Nib depth below the board's surface [m] (negative: lifted).
    pub nib_depth_m: f64,
    /// Normal force on the nib [N].
    pub normal_n: f64,
}

/// Which parts of the log are read: the learned axes, the torque limits, the board's surface.
#[derive(Debug, Clone)]
pub struct LogLayout<'a> {
    /// Axis of each learned DOF.
    pub learned: &'a [usize],
    /// Torque limit per axis [N·m].
    pub tau_max_nm: &'a [f64],
    /// World z of the board's surface in the run [m].
    pub surface_z_m: f64,
    /// Control ticks per NN step.
    pub ticks_per_step: usize,
}

fn column<'t>(trial: &'t Trial, name: &str) -> StabilityResult<(&'t [f64], usize)> {
    let c = trial.columns.get(name).ok_or_else(|| {
        StabilityError::Config(format!(
            "the run's log has no {name} (not an autonomous run?)"
        ))
    })?;
    Ok((&c.values, c.width))
}

fn row(values: &[f64], width: usize, r: usize) -> &[f64] {
    &values[r * width..(r + 1) * width]
}

/// The log's columns the operating points are read from (row-major, `n` axes, `d` DOF).
struct Columns<'t> {
    theta: &'t [f64],
    omega: &'t [f64],
    tau_res: &'t [f64],
    tau_ref: &'t [f64],
    time: &'t [f64],
    nib_p: &'t [f64],
    nib_f: &'t [f64],
    up_theta: &'t [f64],
    up_omega: &'t [f64],
    nn_time: &'t [f64],
    n: usize,
    d: usize,
}

impl<'t> Columns<'t> {
    fn of(trial: &'t Trial, layout: &LogLayout<'_>) -> StabilityResult<Self> {
        let (theta, n) = column(trial, "follower_theta_rad")?;
        let (up_theta, d) = column(trial, "nn_upper_input_theta_rad")?;
        if d != layout.learned.len() || n != layout.tau_max_nm.len() {
            return Err(StabilityError::Config(format!(
                "the log has {n} axes and {d} learned DOF; the analysis expects {} and {}",
                layout.tau_max_nm.len(),
                layout.learned.len()
            )));
        }
        let ticks = theta.len() / n.max(1);
        let steps = up_theta.len() / d.max(1);
        // every column of its width and row count, so that indexing below cannot fail
        let sized = |name: &str, width: usize, rows: usize| -> StabilityResult<&'t [f64]> {
            let (v, w) = column(trial, name)?;
            if w != width || v.len() != width * rows {
                return Err(StabilityError::Config(format!(
                    "the run's log: {name} is {} × {w}, expected {rows} × {width}",
                    v.len() / w.max(1)
                )));
            }
            Ok(v)
        };
        let c = Self {
            theta,
            omega: sized("follower_omega_rad_s", n, ticks)?,
            tau_res: sized("follower_tau_res_nm", n, ticks)?,
            tau_ref: sized("follower_tau_ref_nm", n, ticks)?,
            time: sized("time_secs", 1, ticks)?,
            nib_p: sized("nib_position_m", 3, ticks)?,
            nib_f: sized("nib_force_n", 3, ticks)?,
            up_theta,
            up_omega: sized("nn_upper_input_omega_rad_s", d, steps)?,
            nn_time: sized("nn_time_secs", 1, steps)?,
            n,
            d,
        };
        if ticks < 2 {
            return Err(StabilityError::Config(
                "the run's log has fewer than two ticks".into(),
            ));
        }
        Ok(c)
    }

    /// The point of NN step `k` at tick `i`, accelerations over ±`half` ticks.
    fn point(&self, layout: &LogLayout<'_>, k: usize, i: usize, half: usize) -> OperatingPoint {
        let (n, d) = (self.n, self.d);
        let dt = self.time[1] - self.time[0];
        let th = row(self.theta, n, i).to_vec();
        let om = row(self.omega, n, i).to_vec();
        let (ahead, behind) = (row(self.omega, n, i + half), row(self.omega, n, i - half));
        let accel = (0..n)
            .map(|a| (ahead[a] - behind[a]) / (2.0 * half as f64 * dt))
            .collect();
        let mut x = Vec::with_capacity(5 * d);
        x.extend(layout.learned.iter().map(|&a| th[a]));
        x.extend(layout.learned.iter().map(|&a| om[a]));
        x.extend(layout.learned.iter().map(|&a| self.tau_res[i * n + a]));
        x.extend_from_slice(row(self.up_theta, d, k));
        x.extend_from_slice(row(self.up_omega, d, k));
        let tau = row(self.tau_ref, n, i);
        OperatingPoint {
            nn_step: k,
            t_secs: self.time[i],
            theta_rad: th,
            omega_rad_s: om,
            accel_rad_s2: accel,
            net_input: x,
            saturated: (0..n)
                .map(|a| tau[a].abs() >= layout.tau_max_nm[a] * (1.0 - 1e-9))
                .collect(),
            nib_depth_m: layout.surface_z_m - self.nib_p[i * 3 + 2],
            normal_n: self.nib_f[i * 3 + 2],
        }
    }
}

/// Every `every`-th NN step of `trial` whose ±5-tick window lies inside the log.
pub fn operating_points(
    trial: &Trial,
    layout: &LogLayout<'_>,
    every: usize,
) -> StabilityResult<Vec<OperatingPoint>> {
    const HALF_WINDOW_TICKS: usize = 5;
    let c = Columns::of(trial, layout)?;
    let ticks = c.time.len();
    let mut out = Vec::new();
    for k in (0..c.nn_time.len()).step_by(every.max(1)) {
        let i = k * layout.ticks_per_step;
        if i < HALF_WINDOW_TICKS || i + HALF_WINDOW_TICKS >= ticks {
            continue;
        }
        if (c.time[i] - c.nn_time[k]).abs() > 1e-6 {
            return Err(StabilityError::Config(format!(
                "NN step {k} at {:.4} s is not at tick {i} ({:.4} s)",
                c.nn_time[k], c.time[i]
            )));
        }
        out.push(c.point(layout, k, i, HALF_WINDOW_TICKS));
    }
    Ok(out)
}
