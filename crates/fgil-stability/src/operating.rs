//! The operating points of a run: what the loop looked like at each NN step, from its log.
//!
//! At NN step `k` (tick `10k`): the follower's observed angles, velocities and reaction
//! torques, its acceleration (the observed velocity differenced over ±5 ticks), the network's
//! input as the runtime built it (the observed state of the learned axes and the logged
//! upper-layer input, PID correction included), which axes were saturated, and how deep the
//! nib was in the board (ground truth). The linearization is taken around these.

use fgil_log::read::Trial;
use fgil_sim::{SimError, SimResult};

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

fn column<'t>(trial: &'t Trial, name: &str) -> SimResult<(&'t [f64], usize)> {
    let c = trial.columns.get(name).ok_or_else(|| {
        SimError::Config(format!(
            "the run's log has no {name} (not an autonomous run?)"
        ))
    })?;
    Ok((&c.values, c.width))
}

fn row(values: &[f64], width: usize, r: usize) -> &[f64] {
    &values[r * width..(r + 1) * width]
}

/// Every `every`-th NN step of `trial` whose ±5-tick window lies inside the log.
pub fn operating_points(
    trial: &Trial,
    layout: &LogLayout<'_>,
    every: usize,
) -> SimResult<Vec<OperatingPoint>> {
    let (theta, n) = column(trial, "follower_theta_rad")?;
    let (omega, _) = column(trial, "follower_omega_rad_s")?;
    let (tau_res, _) = column(trial, "follower_tau_res_nm")?;
    let (tau_ref, _) = column(trial, "follower_tau_ref_nm")?;
    let (time, _) = column(trial, "time_secs")?;
    let (nib_p, _) = column(trial, "nib_position_m")?;
    let (nib_f, _) = column(trial, "nib_force_n")?;
    let (up_theta, d) = column(trial, "nn_upper_input_theta_rad")?;
    let (up_omega, _) = column(trial, "nn_upper_input_omega_rad_s")?;
    let (nn_time, _) = column(trial, "nn_time_secs")?;
    if d != layout.learned.len() || n != layout.tau_max_nm.len() {
        return Err(SimError::Config(format!(
            "the log has {n} axes and {d} learned DOF; the analysis expects {} and {}",
            layout.tau_max_nm.len(),
            layout.learned.len()
        )));
    }
    let ticks = time.len();
    let half = 5;
    let dt = if ticks > 1 { time[1] - time[0] } else { 0.0 };
    let mut out = Vec::new();
    for k in (0..nn_time.len()).step_by(every.max(1)) {
        let i = k * layout.ticks_per_step;
        if i < half || i + half >= ticks {
            continue;
        }
        if (time[i] - nn_time[k]).abs() > 1e-6 {
            return Err(SimError::Config(format!(
                "NN step {k} at {:.4} s is not at tick {i} ({:.4} s)",
                nn_time[k], time[i]
            )));
        }
        let th = row(theta, n, i).to_vec();
        let om = row(omega, n, i).to_vec();
        let accel = (0..n)
            .map(|a| {
                (omega[(i + half) * n + a] - omega[(i - half) * n + a]) / (2.0 * half as f64 * dt)
            })
            .collect();
        let mut x = Vec::with_capacity(5 * d);
        x.extend(layout.learned.iter().map(|&a| th[a]));
        x.extend(layout.learned.iter().map(|&a| om[a]));
        x.extend(layout.learned.iter().map(|&a| tau_res[i * n + a]));
        x.extend_from_slice(row(up_theta, d, k));
        x.extend_from_slice(row(up_omega, d, k));
        let saturated = (0..n)
            .map(|a| tau_ref[i * n + a].abs() >= layout.tau_max_nm[a] * (1.0 - 1e-9))
            .collect();
        out.push(OperatingPoint {
            nn_step: k,
            t_secs: time[i],
            theta_rad: th,
            omega_rad_s: om,
            accel_rad_s2: accel,
            net_input: x,
            saturated,
            nib_depth_m: layout.surface_z_m - nib_p[i * 3 + 2],
            normal_n: nib_f[i * 3 + 2],
        });
    }
    Ok(out)
}
