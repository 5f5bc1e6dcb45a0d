//! What viewers draw the arm from, as ROS tools publish it: the URDF (`/robot_description`),
//! every link's frame relative to its parent's (`/tf_static` for fixed joints and
//! `world → root`, `/tf` for moving ones, as robot_state_publisher does from joint states),
//! the ink (`/sim/ink_marker`) and the board's force on the nib (`/sim/nib_force_marker`).
//! Foxglove's 3D panel needs nothing else; RViz, through `ros2 bag play`, should not either
//! (the markers are ROS 2 Humble's whole message), but it is not tried here.
//!
//! The follower's measured angles place the links at every network step (20 ms): the rate
//! viewers animate at, a tenth of the 500 Hz joint states. They are written with the tick's
//! joint states, which come first in a tick: the force arrow shows the last tick's nib and
//! force (2 ms before), and the ink since the last step (the rest at the log's end).

use crate::cdr::Cdr;
use fgil_core::robot::{Profile, Robot, Workspace};
use fgil_core::schedule::{CONTROL_PERIOD_SECS, NN_EVERY_TICKS};
use nalgebra::Isometry3;

/// The frame the simulator's world (and the nib topics) are in; the arm's root sits at its
/// origin (`fgil-sim` builds the arm there).
pub const WORLD_FRAME: &str = "world";
/// Ink points kept for one marker (a network step lays at most 10 ticks' points; more are
/// dropped from the marker, never from `/sim/ink`).
const INK_PER_MARKER: usize = 64;
/// The ink points' drawn size when the log records no `nib_width_m` (a display size only).
const INK_POINT_M: f64 = 0.002;
/// Marker types ARROW and POINTS, action ADD (visualization_msgs/Marker).
const ARROW: i32 = 0;
const POINTS: i32 = 8;
const ADD: i32 = 0;
/// The force arrow's length per newton of the board's force on the nib [m/N] (1 N: 5 cm).
pub const FORCE_ARROW_M_PER_N: f64 = 0.05;

/// The arm's frames and the buffers that place them, sized when the log is shown its arm.
pub(crate) struct ArmView {
    robot: Robot,
    ws: Workspace,
    /// The profile axis whose angle is each robot coordinate.
    axis_of_dof: Vec<usize>,
    q: Vec<f64>,
    frames: Vec<(String, String, bool)>,
    poses: Vec<Isometry3<f64>>,
    period_ns: u64,
    next_ns: u64,
    ink: Vec<[f64; 3]>,
    ink_id: i32,
    nib_width_m: f64,
    /// The nib's position and the board's force on it, as last logged.
    nib_m: [f64; 3],
    force_n: [f64; 3],
}

impl ArmView {
    /// `nib_width_m`: the ink's drawn width (the log's metadata, if it records one).
    pub(crate) fn new(profile: &Profile, nib_width_m: Option<f64>) -> Result<Self, String> {
        let robot = profile.robot().map_err(|e| e.to_string())?;
        let axes = profile.joint_names();
        let axis_of_dof = robot
            .joints()
            .iter()
            .map(|j| axes.iter().position(|a| *a == j.name))
            .collect::<Option<Vec<usize>>>()
            .ok_or_else(|| {
                format!(
                    "the URDF's joints {:?} are not all axes of the profile {axes:?}",
                    robot.joints()
                )
            })?;
        let frames: Vec<(String, String, bool)> = robot
            .link_frames()
            .map(|f| (f.parent.to_string(), f.child.to_string(), f.moving))
            .collect();
        let period_ns = (CONTROL_PERIOD_SECS * f64::from(NN_EVERY_TICKS) * 1e9).round() as u64;
        Ok(Self {
            ws: robot.workspace(),
            q: vec![0.0; robot.n_dof()],
            poses: vec![Isometry3::identity(); frames.len()],
            robot,
            axis_of_dof,
            frames,
            period_ns,
            next_ns: 0,
            ink: Vec::with_capacity(INK_PER_MARKER),
            ink_id: 0,
            nib_m: [0.0; 3],
            force_n: [0.0; 3],
            nib_width_m: nib_width_m
                .filter(|w| w.is_finite() && *w > 0.0)
                .unwrap_or(INK_POINT_M),
        })
    }

    pub(crate) fn root_link(&self) -> &str {
        self.robot.root_link()
    }

    /// Whether a network step is due at run time `t_ns` (then the next is a period on).
    pub(crate) fn due(&mut self, t_ns: u64) -> bool {
        if t_ns < self.next_ns {
            return false;
        }
        self.next_ns = t_ns - t_ns % self.period_ns + self.period_ns;
        true
    }

    /// `/tf_static`: world → root, and every fixed joint (at the zero pose: they never move).
    pub(crate) fn encode_static(&self, cdr: &mut Cdr, stamp_ns: u64) {
        let mut ws = self.robot.workspace();
        let mut poses = vec![Isometry3::identity(); self.frames.len()];
        let zero = vec![0.0; self.robot.n_dof()];
        // Cannot fail: the coordinates are the model's own count of zeros.
        let _ = self
            .robot
            .parent_from_child_into(&zero, &mut ws, &mut poses);
        let fixed = self
            .frames
            .iter()
            .zip(&poses)
            .filter(|((_, _, moving), _)| !moving);
        cdr.begin().u32(1 + fixed.clone().count() as u32);
        transform(
            cdr,
            stamp_ns,
            (WORLD_FRAME, self.root_link()),
            &Isometry3::identity(),
        );
        for ((parent, child, _), pose) in fixed {
            transform(cdr, stamp_ns, (parent, child), pose);
        }
    }

    /// `/tf`: every moving joint's transform at the follower's angles `theta` (profile axes).
    pub(crate) fn encode_moving(
        &mut self,
        cdr: &mut Cdr,
        stamp_ns: u64,
        theta: &[f64],
    ) -> Result<(), String> {
        for (q, &axis) in self.q.iter_mut().zip(&self.axis_of_dof) {
            *q = theta.get(axis).copied().unwrap_or(0.0);
        }
        self.robot
            .parent_from_child_into(&self.q, &mut self.ws, &mut self.poses)
            .map_err(|e| format!("/tf: {e}"))?;
        let moving = self
            .frames
            .iter()
            .zip(&self.poses)
            .filter(|((_, _, m), _)| *m);
        cdr.begin().u32(moving.clone().count() as u32);
        for ((parent, child, _), pose) in moving {
            transform(cdr, stamp_ns, (parent, child), pose);
        }
        Ok(())
    }

    /// The nib's position as last logged (the force arrow's start).
    pub(crate) fn nib(&mut self, p: [f64; 3]) {
        self.nib_m = p;
    }

    /// The board's force on the nib as last logged.
    pub(crate) fn force(&mut self, f: [f64; 3]) {
        self.force_n = f;
    }

    /// The force arrow: an ARROW marker from the nib along the force (one id, replaced at
    /// every network step).
    pub(crate) fn encode_force(&self, cdr: &mut Cdr, stamp_ns: u64) {
        let (p, f) = (self.nib_m, self.force_n);
        let tip = [0, 1, 2].map(|i| p[i] + f[i] * FORCE_ARROW_M_PER_N);
        // shaft and head diameters, head length; red
        let look = ([0.003, 0.006, 0.008], [0.9, 0.2, 0.1, 1.0]);
        marker(cdr, (stamp_ns, "nib_force", 0, ARROW), look, &[p, tip]);
    }

    /// An ink point laid (kept for the next marker).
    pub(crate) fn ink(&mut self, p: [f64; 3]) {
        if self.ink.len() < INK_PER_MARKER {
            self.ink.push(p);
        }
    }

    /// The marker of the ink laid since the last one (false: none laid, nothing encoded).
    pub(crate) fn encode_ink(&mut self, cdr: &mut Cdr, stamp_ns: u64) -> bool {
        if self.ink.is_empty() {
            return false;
        }
        let w = self.nib_width_m;
        let look = ([w, w, 0.0], [0.05, 0.1, 0.6, 1.0]); // dark blue ink
        marker(cdr, (stamp_ns, "ink", self.ink_id, POINTS), look, &self.ink);
        self.ink.clear();
        self.ink_id = self.ink_id.wrapping_add(1);
        true
    }
}

/// One `visualization_msgs/Marker` in the world frame: `(stamp, ns, id, type)`, `(scale,
/// rgba)` and its points; action ADD, identity pose, lifetime 0 (kept), not frame-locked, the
/// texture and mesh fields empty.
fn marker(
    cdr: &mut Cdr,
    (stamp_ns, ns, id, kind): (u64, &str, i32, i32),
    (scale, rgba): ([f64; 3], [f32; 4]),
    points: &[[f64; 3]],
) {
    cdr.begin()
        .header(stamp_ns, WORLD_FRAME)
        .string(ns)
        .i32(id)
        .i32(kind)
        .i32(ADD)
        .f64_fields(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
        .f64_fields(&scale);
    for c in rgba {
        cdr.f32(c);
    }
    cdr.i32(0).u32(0).bool(false).u32(points.len() as u32);
    for p in points {
        cdr.f64_fields(p);
    }
    cdr.u32(0).string(""); // colors, texture_resource
    cdr.header(0, "").string("").u32(0); // texture: header, format, data
    cdr.u32(0).string("").string(""); // uv_coordinates, text, mesh_resource
    cdr.string("").u32(0).bool(false); // mesh_file: filename, data; mesh_use_embedded_materials
}

/// One `geometry_msgs/TransformStamped`: `parent_from_child`.
fn transform(cdr: &mut Cdr, stamp_ns: u64, (parent, child): (&str, &str), pose: &Isometry3<f64>) {
    let t = pose.translation.vector;
    let q = pose.rotation.coords; // (x, y, z, w)
    cdr.header(stamp_ns, parent)
        .string(child)
        .f64_fields(&[t.x, t.y, t.z])
        .f64_fields(&[q.x, q.y, q.z, q.w]);
}
