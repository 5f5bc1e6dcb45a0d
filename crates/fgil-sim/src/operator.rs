//! The simulated human: a hand point moved by Cartesian impedance along a stroke plan.
//!
//! The plan is a list of nib targets at the control rate: hover above a stroke's start, press
//! down (target `press_n / k` below the board), trace the stroke at the writing speed, lift,
//! travel at hover height to the next stroke. The hand applies, at the nib point,
//!
//! ```text
//! F = K (p* − p) − D ṗ,        M = K_r · log(R* Rᵀ) − D_r ω
//! ```
//!
//! (for an arm that holds only the pen's axis, `M = K_r · θ n − D_r ω⊥`: `θ n` the rotation
//! taking the pen's axis onto the board's normal, `ω⊥` the angular velocity across the pen).
//!
//! with per-trial variation from a seed: speed, size, offset, pressing force, tremor.

use fgil_core::robot::PenHold;
use fgil_font::Stroke;
use nalgebra::{Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Operator constants.
#[derive(Debug, Clone, PartialEq)]
pub struct OperatorParams {
    /// Translational stiffness K [N/m].
    pub stiffness_n_per_m: f64,
    /// Translational damping D [N·s/m].
    pub damping_ns_per_m: f64,
    /// Rotational stiffness K_r [N·m/rad].
    pub rot_stiffness_nm_per_rad: f64,
    /// Rotational damping D_r [N·m·s/rad].
    pub rot_damping_nms_per_rad: f64,
    /// Nominal writing speed [m/s].
    pub speed_m_s: f64,
    /// Nominal pressing force [N].
    pub press_n: f64,
    /// Hover height above the board between strokes [m].
    pub hover_m: f64,
    /// Tremor amplitude [m] (8–12 Hz).
    pub tremor_m: f64,
}

impl Default for OperatorParams {
    fn default() -> Self {
        Self {
            stiffness_n_per_m: 400.0,
            damping_ns_per_m: 15.0,
            rot_stiffness_nm_per_rad: 3.0,
            rot_damping_nms_per_rad: 0.05,
            speed_m_s: 0.04,
            press_n: 1.5,
            hover_m: 0.012,
            tremor_m: 2e-4,
        }
    }
}

/// The per-trial human variation drawn from a seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variation {
    /// Speed factor.
    pub speed: f64,
    /// Size factor.
    pub size: f64,
    /// Offset on the board (u, v) [m].
    pub offset_m: [f64; 2],
    /// Pressing force factor.
    pub press: f64,
    /// Tremor frequency [Hz] and phases.
    pub tremor_hz: f64,
    /// Tremor phases (u, v) [rad].
    pub tremor_phase: [f64; 2],
}

impl Variation {
    /// No variation.
    pub fn none() -> Self {
        Self {
            speed: 1.0,
            size: 1.0,
            offset_m: [0.0; 2],
            press: 1.0,
            tremor_hz: 10.0,
            tremor_phase: [0.0; 2],
        }
    }

    /// Variation of trial `seed`: speed ±15 %, size ±8 %, offset ±3 mm, press ±20 %.
    pub fn from_seed(seed: u64) -> Self {
        let mut r = ChaCha8Rng::seed_from_u64(seed);
        Self {
            speed: r.random_range(0.85..1.15),
            size: r.random_range(0.92..1.08),
            offset_m: [r.random_range(-0.003..0.003), r.random_range(-0.003..0.003)],
            press: r.random_range(0.8..1.2),
            tremor_hz: r.random_range(8.0..12.0),
            tremor_phase: [
                r.random_range(0.0..std::f64::consts::TAU),
                r.random_range(0.0..std::f64::consts::TAU),
            ],
        }
    }
}

/// One target of the plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// Nib target in board coordinates (u, v) [m] and height above the board [m].
    pub uvz_m: [f64; 3],
    /// Pen meant to be down.
    pub pressing: bool,
}

/// A plan sampled at `dt_secs`.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Targets, one per tick.
    pub targets: Vec<Target>,
}

fn push_move(
    out: &mut Vec<Target>,
    from: [f64; 3],
    to: [f64; 3],
    secs: f64,
    dt: f64,
    pressing: bool,
) {
    let n = (secs / dt).ceil().max(1.0) as usize;
    for i in 1..=n {
        // Minimum-jerk blend: the hand starts and stops smoothly.
        let s = i as f64 / n as f64;
        let b = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
        let p = [0, 1, 2].map(|k| from[k] + (to[k] - from[k]) * b);
        out.push(Target { uvz_m: p, pressing });
    }
}

fn push_stroke(out: &mut Vec<Target>, pts: &[[f64; 2]], z: f64, speed: f64, dt: f64) {
    let step = speed * dt;
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let n = (len / step).ceil().max(1.0) as usize;
        for i in 1..=n {
            let s = i as f64 / n as f64;
            out.push(Target {
                uvz_m: [a[0] + (b[0] - a[0]) * s, a[1] + (b[1] - a[1]) * s, z],
                pressing: true,
            });
        }
    }
}

impl Plan {
    /// The plan for `strokes` (board coordinates [m]) with operator `p` and variation `v`.
    /// `press_depth_m` is how far below the board the pressing target sits.
    pub fn new(strokes: &[Stroke], p: &OperatorParams, v: &Variation, dt: f64) -> Self {
        let map = |q: &[f64; 2]| [q[0] * v.size + v.offset_m[0], q[1] * v.size + v.offset_m[1]];
        let depth = -p.press_n * v.press / p.stiffness_n_per_m;
        let speed = p.speed_m_s * v.speed;
        let mut out = Vec::new();
        let first = strokes
            .first()
            .and_then(|s| s.first())
            .map(map)
            .unwrap_or([0.0; 2]);
        let mut at = [first[0], first[1], p.hover_m];
        push_move(&mut out, at, at, 0.4, dt, false);
        for s in strokes.iter().filter(|s| !s.is_empty()) {
            let pts: Vec<[f64; 2]> = s.iter().map(map).collect();
            let start = [pts[0][0], pts[0][1], p.hover_m];
            let dist = ((start[0] - at[0]).powi(2) + (start[1] - at[1]).powi(2)).sqrt();
            push_move(&mut out, at, start, 0.15 + dist / (1.5 * speed), dt, false);
            push_move(&mut out, start, [start[0], start[1], depth], 0.3, dt, true);
            push_stroke(&mut out, &pts, depth, speed, dt);
            let end = pts[pts.len() - 1];
            push_move(
                &mut out,
                [end[0], end[1], depth],
                [end[0], end[1], p.hover_m],
                0.3,
                dt,
                false,
            );
            at = [end[0], end[1], p.hover_m];
        }
        push_move(&mut out, at, at, 0.3, dt, false);
        Self { targets: out }
    }

    /// Duration [s].
    pub fn secs(&self, dt: f64) -> f64 {
        self.targets.len() as f64 * dt
    }
}

/// The hand's wrench on the nib toward target `p_star`, orientation `r_star`: with
/// [`PenHold::Full`] the whole orientation, with [`PenHold::Axis`] only the pen's axis (tool
/// z), neither twisting the pen about its axis nor damping that spin, which an arm with fewer
/// than six nib axes cannot follow (the hand would fight the arm's position).
pub fn hand_wrench(
    p: &OperatorParams,
    (p_star, pos, vel): (&Vector3<f64>, &Vector3<f64>, &Vector3<f64>),
    (r_star, rot, omega): (&Rotation3<f64>, &Rotation3<f64>, &Vector3<f64>),
    hold: PenHold,
) -> (Vector3<f64>, Vector3<f64>) {
    let f = p.stiffness_n_per_m * (p_star - pos) - p.damping_ns_per_m * vel;
    let (e, w) = match hold {
        // Quaternions: the log of a rotation matrix product can hit acos(1 + ε) = NaN.
        PenHold::Full => (
            (nalgebra::UnitQuaternion::from_rotation_matrix(r_star)
                * nalgebra::UnitQuaternion::from_rotation_matrix(rot).inverse())
            .scaled_axis(),
            *omega,
        ),
        PenHold::Axis => {
            let (a, a_star) = (rot * Vector3::z(), r_star * Vector3::z());
            let sin_e = a.cross(&a_star);
            let angle = sin_e.norm().atan2(a.dot(&a_star));
            let e = sin_e
                .try_normalize(1e-12)
                .map_or_else(Vector3::zeros, |n| n * angle);
            (e, omega - a * a.dot(omega))
        }
    };
    let m = p.rot_stiffness_nm_per_rad * e - p.rot_damping_nms_per_rad * w;
    (f, m)
}

/// Tremor offset (u, v) at time `t` [m].
pub fn tremor(p: &OperatorParams, v: &Variation, t_secs: f64) -> [f64; 2] {
    let w = std::f64::consts::TAU * v.tremor_hz * t_secs;
    [
        p.tremor_m * (w + v.tremor_phase[0]).sin(),
        p.tremor_m * (1.13 * w + v.tremor_phase[1]).sin(),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Holding only the pen's axis: the torque turns the pen's axis toward the board's
    /// normal (about their cross product), never twists it about its own axis, and damps
    /// only the rotation across it.
    #[test]
    fn an_axis_hold_aligns_the_pen_and_leaves_its_spin() {
        let p = OperatorParams::default();
        let zero = Vector3::zeros();
        let down = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::new(
            -1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0,
        ));
        // the pen 0.1 rad off vertical about world y, and spun 0.5 rad about its axis
        let tilted = Rotation3::from_axis_angle(&Vector3::y_axis(), 0.1)
            * down
            * Rotation3::from_axis_angle(&Vector3::z_axis(), 0.5);
        let spin = tilted * Vector3::z(); // an angular velocity along the pen
        let (_, m) = hand_wrench(
            &p,
            (&zero, &zero, &zero),
            (&down, &tilted, &spin),
            PenHold::Axis,
        );
        let want = -0.1 * p.rot_stiffness_nm_per_rad; // back about y, by the tilt alone
        assert!(
            (m.y - want).abs() < 1e-9 && m.x.abs() < 1e-9 && m.z.abs() < 1e-9,
            "{m:?}"
        );
        let (_, full) = hand_wrench(
            &p,
            (&zero, &zero, &zero),
            (&down, &tilted, &zero),
            PenHold::Full,
        );
        assert!(
            full.z.abs() > 0.1 * p.rot_stiffness_nm_per_rad,
            "the full hold twists: {full:?}"
        );
    }
}
