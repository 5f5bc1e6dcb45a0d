//! The safety supervisor every loop runs, whatever drives the arm and whatever the plant: at
//! every control tick, on the measured state and the command,
//!
//! ```text
//! joint      θ_i ∉ [θ_i,min, θ_i,max]                        → Fault::Joint
//! speed      |θ̇_i| > θ̇_i,max                                  → Fault::Velocity
//! saturation |τ^ref_i| = τ_i,max for more than T_sat of the last T_win → Fault::Saturation
//! tracking   |θ^ref_i − θ_i| > e_i,max (a drive with a reference)  → Fault::Tracking
//! ```
//!
//! The reference is the record in playback and the leader in teleoperation (position
//! tracking, `tracking_error_rad`), and the network's held angle command in an autonomous run
//! (`command_tracking_error_rad`, looser: the hybrid law trades position for force, so the arm
//! stands off its command wherever the pen presses).
//!
//! The first violation is latched; the loop then brakes (holds the angles measured at the
//! fault) for the brake time and ends the run. Nothing here allocates after construction.

use crate::error::{CoreError, Result};
use crate::runtime::Fault;

/// The longest saturation window [s]: its ring holds one flag per tick and axis.
pub const MAX_SATURATION_WINDOW_SECS: f64 = 10.0;

/// What the supervisor enforces on one arm: the arm's profile, not a user's choice.
#[derive(Debug, Clone, PartialEq)]
pub struct SafetyLimits {
    /// (lower, upper) angle of every axis [rad].
    pub joint_limits_rad: Vec<(f64, f64)>,
    /// Largest |θ̇| of every axis [rad/s].
    pub velocity_limit_rad_s: Vec<f64>,
    /// Largest |θ^ref − θ| of every axis under position tracking (playback, teleoperation)
    /// [rad].
    pub tracking_error_rad: Vec<f64>,
    /// Largest |θ^cmd − θ| of every axis in an autonomous run [rad].
    pub command_tracking_error_rad: Vec<f64>,
    /// An axis at its torque limit for longer than this in total within the last
    /// `saturation_window_secs` faults [s].
    pub max_saturated_secs: f64,
    /// The window of the saturation guard [s].
    pub saturation_window_secs: f64,
}

impl SafetyLimits {
    /// An arm's limits from its profile (with their sources there), within these joint
    /// limits. The tracking bounds are of the servos' angles: a prismatic axis's through its
    /// linkage (the OpenMANIPULATOR-X gripper's 0.1 rad is 1.2 mm).
    pub fn from_profile(p: &crate::robot::Profile, joint_limits_rad: Vec<(f64, f64)>) -> Self {
        let per_servo = |rad: f64| p.per_axis(|a| rad * a.servo.joint_per_servo_rad());
        Self {
            joint_limits_rad,
            velocity_limit_rad_s: p.per_axis(|a| a.velocity_limit_rad_s),
            tracking_error_rad: per_servo(p.safety.tracking_error_rad),
            command_tracking_error_rad: per_servo(p.safety.command_tracking_error_rad),
            max_saturated_secs: p.safety.max_saturated_secs,
            saturation_window_secs: p.safety.saturation_window_secs,
        }
    }

    /// Refuses limits the supervisor cannot use on `n` axes, naming the limit.
    pub fn validate(&self, n: usize) -> Result<()> {
        for (what, len) in [
            ("joint_limits_rad", self.joint_limits_rad.len()),
            ("velocity_limit_rad_s", self.velocity_limit_rad_s.len()),
            ("tracking_error_rad", self.tracking_error_rad.len()),
            (
                "command_tracking_error_rad",
                self.command_tracking_error_rad.len(),
            ),
        ] {
            if len != n {
                return Err(CoreError::Shape {
                    what,
                    expected: n,
                    got: len,
                });
            }
        }
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let bad = |name: &'static str, value: f64| CoreError::InvalidParameter {
            block: "SafetyLimits",
            name,
            value,
            why: "must be positive and finite",
        };
        for &(lo, hi) in &self.joint_limits_rad {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(bad("joint_limits_rad", hi - lo));
            }
        }
        if let Some(&v) = self.velocity_limit_rad_s.iter().find(|v| !positive(**v)) {
            return Err(bad("velocity_limit_rad_s", v));
        }
        for (name, v) in [
            ("tracking_error_rad", &self.tracking_error_rad),
            (
                "command_tracking_error_rad",
                &self.command_tracking_error_rad,
            ),
        ] {
            if let Some(&v) = v.iter().find(|v| !positive(**v)) {
                return Err(bad(name, v));
            }
        }
        if !positive(self.max_saturated_secs) {
            return Err(bad("max_saturated_secs", self.max_saturated_secs));
        }
        let window = self.saturation_window_secs;
        match window >= self.max_saturated_secs && window <= MAX_SATURATION_WINDOW_SECS {
            true => Ok(()),
            false => Err(CoreError::InvalidParameter {
                block: "SafetyLimits",
                name: "saturation_window_secs",
                value: self.saturation_window_secs,
                why: "must be at least max_saturated_secs and at most 10 s",
            }),
        }
    }
}

/// What one tick shows the supervisor.
#[derive(Debug, Clone, Copy)]
pub struct Watched<'a> {
    /// Control tick.
    pub k: u64,
    /// The arm ([`super::FOLLOWER`] or [`super::LEADER`]).
    pub arm: usize,
    /// Measured angles [rad].
    pub theta_rad: &'a [f64],
    /// Velocities [rad/s].
    pub omega_rad_s: &'a [f64],
    /// The command of this tick [N·m].
    pub tau_ref_nm: &'a [f64],
    /// The torque limits the command was clamped to [N·m].
    pub tau_max_nm: &'a [f64],
    /// The angles the drive is tracking, if it tracks any [rad].
    pub reference: Option<Tracked<'a>>,
}

/// What a drive tracks, and so which bound applies.
#[derive(Debug, Clone, Copy)]
pub enum Tracked<'a> {
    /// A position reference (playback's record, teleoperation's leader) [rad].
    Position(&'a [f64]),
    /// The network's held angle command (an autonomous run) [rad].
    Command(&'a [f64]),
}

/// The supervisor's state: per-axis saturation windows, sized at construction.
#[derive(Debug, Clone)]
pub struct Supervisor {
    limits: SafetyLimits,
    /// Saturated or not, per tick of the window and axis: `window[tick % w * n + axis]`.
    window: Vec<bool>,
    /// Saturated ticks in the window, per axis.
    saturated: Vec<u64>,
    window_ticks: usize,
    max_saturated_ticks: u64,
    ticks_seen: usize,
}

impl Supervisor {
    /// The supervisor of an arm of `n` axes ticking every `dt_secs`.
    pub fn new(limits: SafetyLimits, n: usize, dt_secs: f64) -> Result<Self> {
        limits.validate(n)?;
        let window_ticks = ((limits.saturation_window_secs / dt_secs).round() as usize).max(1);
        Ok(Self {
            max_saturated_ticks: (limits.max_saturated_secs / dt_secs).round() as u64,
            window: vec![false; window_ticks * n],
            saturated: vec![0; n],
            window_ticks,
            ticks_seen: 0,
            limits,
        })
    }

    /// Forgets the saturation windows (a new run).
    pub fn reset(&mut self) {
        self.window.fill(false);
        self.saturated.fill(0);
        self.ticks_seen = 0;
    }

    /// The first limit tick `w` violates, axis by axis (joint, speed, saturation, tracking).
    pub fn check(&mut self, w: Watched<'_>) -> Option<Fault> {
        let n = self.saturated.len();
        let row = self.ticks_seen % self.window_ticks * n;
        self.ticks_seen += 1;
        let mut fault = None;
        for i in 0..n {
            // every axis's window moves on, even past the first violation
            let at_limit = w.tau_ref_nm[i].abs() >= w.tau_max_nm[i];
            let old = std::mem::replace(&mut self.window[row + i], at_limit);
            self.saturated[i] = self.saturated[i] + u64::from(at_limit) - u64::from(old);
            if fault.is_none() {
                fault = self.axis_fault(&w, i);
            }
        }
        fault
    }

    /// The fault of axis `i` at tick `w`, if any.
    fn axis_fault(&self, w: &Watched<'_>, i: usize) -> Option<Fault> {
        let l = &self.limits;
        let (tick, arm, axis) = (w.k, w.arm, i);
        let (theta_rad, omega_rad_s) = (w.theta_rad[i], w.omega_rad_s[i]);
        let (lo, hi) = l.joint_limits_rad[i];
        if !(lo..=hi).contains(&theta_rad) {
            return Some(Fault::Joint {
                tick,
                arm,
                axis,
                theta_rad,
            });
        }
        let limit_rad_s = l.velocity_limit_rad_s[i];
        if omega_rad_s.abs() > limit_rad_s {
            return Some(Fault::Velocity {
                tick,
                arm,
                axis,
                omega_rad_s,
                limit_rad_s,
            });
        }
        if self.saturated[i] > self.max_saturated_ticks {
            let (secs, tau_nm) = (l.max_saturated_secs, w.tau_ref_nm[i]);
            let window_secs = l.saturation_window_secs;
            return Some(Fault::Saturation {
                tick,
                arm,
                axis,
                secs,
                window_secs,
                tau_nm,
            });
        }
        let (reference, bound_rad) = match w.reference? {
            Tracked::Position(r) => (r, l.tracking_error_rad[i]),
            Tracked::Command(r) => (r, l.command_tracking_error_rad[i]),
        };
        let error_rad = reference[i] - theta_rad;
        (error_rad.abs() > bound_rad).then_some(Fault::Tracking {
            tick,
            arm,
            axis,
            error_rad,
            bound_rad,
        })
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    const N: usize = 2;
    const DT: f64 = 0.002;

    fn limits() -> SafetyLimits {
        SafetyLimits {
            joint_limits_rad: vec![(-1.0, 1.0); N],
            velocity_limit_rad_s: vec![2.0, 6.0],
            tracking_error_rad: vec![0.1; N],
            command_tracking_error_rad: vec![0.35; N],
            max_saturated_secs: 0.05,
            saturation_window_secs: 0.5,
        }
    }

    /// One tick at rest at `theta` with command `tau` (limit 1 N·m) and `reference`.
    fn tick<'a>(
        k: u64,
        theta: &'a [f64],
        omega: &'a [f64],
        tau: &'a [f64],
        reference: Option<Tracked<'a>>,
    ) -> Watched<'a> {
        Watched {
            k,
            arm: crate::control_loop::FOLLOWER,
            theta_rad: theta,
            omega_rad_s: omega,
            tau_ref_nm: tau,
            tau_max_nm: &[1.0, 1.0],
            reference,
        }
    }

    #[test]
    fn each_guard_names_its_axis_and_value() {
        let mut s = Supervisor::new(limits(), N, DT).unwrap();
        let (rest, zero) = ([0.0, 0.0], [0.0, 0.0]);
        assert_eq!(s.check(tick(0, &rest, &zero, &zero, None)), None);
        let f = s.check(tick(1, &[0.0, 1.2], &zero, &zero, None)).unwrap();
        assert!(
            matches!(
                f,
                Fault::Joint {
                    tick: 1,
                    axis: 1,
                    ..
                }
            ),
            "{f}"
        );
        let f = s.check(tick(2, &rest, &[-2.5, 0.0], &zero, None)).unwrap();
        assert!(matches!(f, Fault::Velocity { axis: 0, .. }), "{f}");
        assert!(f.to_string().contains("velocity guard"), "{f}");
        let r = [0.0, 0.15];
        let position = Some(Tracked::Position(&r));
        let f = s.check(tick(3, &rest, &zero, &zero, position)).unwrap();
        assert!(matches!(f, Fault::Tracking { axis: 1, .. }), "{f}");
        // the same error against a network's command is within its looser bound
        let command = Some(Tracked::Command(&r));
        assert_eq!(s.check(tick(4, &rest, &zero, &zero, command)), None);
    }

    #[test]
    fn saturation_counts_within_its_window_only() {
        let mut s = Supervisor::new(limits(), N, DT).unwrap();
        let (rest, zero) = ([0.0, 0.0], [0.0, 0.0]);
        let at_limit = [0.0, -1.0];
        let mut k = 0;
        // 25 saturated ticks (0.05 s) spread over the window: allowed
        for i in 0..250 {
            let tau = if i % 10 == 0 { &at_limit } else { &zero };
            assert_eq!(s.check(tick(k, &rest, &zero, tau, None)), None, "tick {k}");
            k += 1;
        }
        // a quiet window forgets them: 25 more in a row are allowed too
        for _ in 0..250 {
            assert_eq!(s.check(tick(k, &rest, &zero, &zero, None)), None);
            k += 1;
        }
        for _ in 0..25 {
            assert_eq!(s.check(tick(k, &rest, &zero, &at_limit, None)), None);
            k += 1;
        }
        // the 26th within the window trips
        let f = s.check(tick(k, &rest, &zero, &at_limit, None)).unwrap();
        assert!(matches!(f, Fault::Saturation { axis: 1, .. }), "{f}");
        s.reset();
        assert_eq!(s.check(tick(0, &rest, &zero, &at_limit, None)), None);
    }

    #[test]
    fn bad_limits_are_refused_by_name() {
        let named = |l: SafetyLimits| Supervisor::new(l, N, DT).err().unwrap().to_string();
        let mut l = limits();
        l.velocity_limit_rad_s[1] = 0.0;
        assert!(named(l).contains("velocity_limit_rad_s"));
        let mut l = limits();
        l.joint_limits_rad[0] = (1.0, -1.0);
        assert!(named(l).contains("joint_limits_rad"));
        for window in [0.01, 11.0] {
            let mut l = limits();
            l.saturation_window_secs = window;
            assert!(named(l).contains("saturation_window_secs"), "{window}");
        }
        let mut l = limits();
        l.tracking_error_rad.pop();
        assert!(named(l).contains("tracking_error_rad"));
    }
}
