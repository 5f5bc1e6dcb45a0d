//! A planned text as an upper-layer record: the same topics as a direct teaching (follower
//! joint states, nib pose, ink), mode `planned`, so that `run` and `playback` take it as they
//! take a teaching, and its ink (the font's strokes on the board) is the reference the runs
//! are scored against.

use crate::error::{PlanError, PlanResult};
use crate::joints::{joint_path, JointPath};
use crate::path::{nib_path, NibPath, PlanParams};
use fgil_core::robot::Profile;
use fgil_core::schedule::CONTROL_PERIOD_SECS;
use fgil_font::{text_strokes_by_char, Stroke};
use fgil_log::staged::Staged;
use fgil_log::{Topic, TrialLog};
use fgil_sim::board::BoardParams;
use fgil_sim::frames::{board_to_world, pen_down};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A planned text: what to write, where, the nib path and the joint trajectory.
#[derive(Debug, Clone)]
pub struct TextPlan {
    /// Its axes (URDF joint names), the joint trajectory's columns.
    pub axes: Vec<String>,
    /// The text.
    pub text: String,
    /// Character height [m].
    pub char_height_m: f64,
    /// The board.
    pub board: BoardParams,
    /// Each character's strokes, board coordinates [m].
    pub chars: Vec<(char, Vec<Stroke>)>,
    /// The nib path, every tick.
    pub path: NibPath,
    /// The joint trajectory, every tick.
    pub joints: JointPath,
}

/// The longest text planned: 200 characters of the smallest height (5 mm) already span
/// 0.85 m, more than the arm reaches.
pub const MAX_TEXT_CHARS: usize = 200;

/// Refuses an output a plan cannot be written to, before any planning: a `.mcap` file name,
/// not an existing directory, in a directory that exists.
pub fn check_plan_output(out: &Path) -> PlanResult<()> {
    fgil_log::staged::check_destination(out, "mcap", &[])?;
    match out.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(dir) if dir.exists() && !dir.is_dir() => Err(PlanError::Config(format!(
            "output {}: {} is not a directory",
            out.display(),
            dir.display()
        ))),
        _ => Ok(()),
    }
}

/// `out`'s folder, made if missing (as `teach` and `run` make theirs), once the plan is made.
fn make_folder(out: &Path) -> PlanResult<()> {
    match out.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(dir) => std::fs::create_dir_all(dir).map_err(|e| PlanError::File {
            path: dir.display().to_string(),
            message: format!("cannot create the output directory: {e}"),
        }),
        None => Ok(()),
    }
}

/// `text` for a message: its first 32 characters.
fn quoted(text: &str) -> String {
    let head: String = text.chars().take(32).collect();
    if head.len() < text.len() {
        format!("{head:?}…")
    } else {
        format!("{head:?}")
    }
}

/// Plans `text` (`char_height_m` high, centred on the board) on the board at `height_m`;
/// refuses text the arm cannot write — before anything moves — naming the character, where on
/// the board, and why.
pub fn plan_text(
    profile: &Profile,
    text: &str,
    char_height_m: f64,
    height_m: f64,
    params: &PlanParams,
) -> PlanResult<TextPlan> {
    if !(char_height_m.is_finite() && (0.005..=0.2).contains(&char_height_m)) {
        return Err(PlanError::Config(format!(
            "character height {:.1} mm is outside 5..200 mm",
            char_height_m * 1e3
        )));
    }
    let n = text.chars().count();
    if n > MAX_TEXT_CHARS {
        return Err(PlanError::Config(format!(
            "the text {} has {n} characters; at most {MAX_TEXT_CHARS} are planned",
            quoted(text)
        )));
    }
    let board = BoardParams::at_height(&profile.board, height_m)?;
    let chars = text_strokes_by_char(text, char_height_m)?;
    let path = nib_path(&chars, params, CONTROL_PERIOD_SECS);
    let robot = profile.robot()?;
    let every = fgil_core::schedule::NN_EVERY_TICKS as usize;
    // an arm that holds only the pen's axis cannot hold its spin
    let spin = match profile.pen_hold {
        fgil_core::robot::PenHold::Full => params.spin,
        fgil_core::robot::PenHold::Axis => crate::Spin::Free,
    };
    let joints =
        joint_path((profile, &robot), &board, &path, every, spin).map_err(|(i, why)| {
            let Some(p) = path.points.get(i) else {
                return PlanError::Config(format!("cannot write {}: {why}", quoted(text)));
            };
            let (c, k) = (chars[p.char_index].0, p.char_index + 1);
            PlanError::Config(format!(
                "cannot write {}: character {c:?} (#{k}) at (u, v) = ({:.1}, {:.1}) mm on the \
             board at h = {:.0} mm: {why}",
                quoted(text),
                p.uvz_m[0] * 1e3,
                p.uvz_m[1] * 1e3,
                height_m * 1e3
            ))
        })?;
    Ok(TextPlan {
        axes: profile
            .joint_names()
            .iter()
            .map(|s| s.to_string())
            .collect(),
        text: text.to_string(),
        char_height_m,
        board,
        chars,
        path,
        joints,
    })
}

/// Writes `plan`, made for the arm of `profile`, to `out` (`.mcap`; staged: a failed write
/// leaves no file behind), with the arm for viewers (the planned angles on `/tf`).
pub fn write_plan(plan: &TextPlan, profile: &Profile, out: &Path) -> PlanResult<PathBuf> {
    check_plan_output(out)?;
    if plan
        .axes
        .iter()
        .map(String::as_str)
        .ne(profile.joint_names())
    {
        return Err(PlanError::Config(format!(
            "the plan's axes {:?} are not the arm {}'s {:?}",
            plan.axes,
            profile.name,
            profile.joint_names()
        )));
    }
    make_folder(out)?;
    let staged = Staged::new(out);
    let mut log = TrialLog::create(staged.path(), &metadata(plan))?;
    let written = match log.show_arm(profile) {
        Ok(()) => log_ticks(plan, &mut log),
        Err(e) => Err(e.into()),
    };
    let closed = log.finish();
    written?;
    closed?;
    Ok(staged.commit()?)
}

fn log_ticks(plan: &TextPlan, log: &mut TrialLog) -> PlanResult<()> {
    let n = plan.axes.len();
    let axes: Vec<&str> = plan.axes.iter().map(String::as_str).collect();
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(&pen_down());
    let q_xyzw = [q.i, q.j, q.k, q.w];
    let zeros = vec![0.0; n];
    let dt_ns = (CONTROL_PERIOD_SECS * 1e9).round() as u64;
    for (k, p) in plan.path.points.iter().enumerate() {
        let t_ns = k as u64 * dt_ns;
        let (theta, omega) = (
            &plan.joints.theta_rad[k * n..(k + 1) * n],
            &plan.joints.omega_rad_s[k * n..(k + 1) * n],
        );
        log.joints(Topic::FollowerJoints, t_ns, &axes, theta, omega, &zeros)?;
        let w = board_to_world(&plan.board, p.uvz_m);
        log.pose(t_ns, [w.x, w.y, w.z], q_xyzw)?;
        if p.pressing && p.uvz_m[2] < 0.0 {
            let ink = board_to_world(&plan.board, [p.uvz_m[0], p.uvz_m[1], 0.0]);
            log.ink(t_ns, [ink.x, ink.y, ink.z])?;
        }
        log.maybe_flush(t_ns)?;
    }
    Ok(())
}

fn metadata(plan: &TextPlan) -> BTreeMap<String, String> {
    let b = &plan.board;
    [
        ("format", "fgil-log/1".to_string()),
        ("mode", "planned".to_string()),
        ("drawing", format!("text:{}", plan.text)),
        ("char_height_m", format!("{}", plan.char_height_m)),
        ("board_height_m", format!("{}", b.height_m)),
        ("board_center_x_m", format!("{}", b.center_xy_m[0])),
        ("board_center_y_m", format!("{}", b.center_xy_m[1])),
        ("nib_width_m", format!("{}", b.nib_width_m)),
        ("control_dt_secs", format!("{CONTROL_PERIOD_SECS}")),
        ("axes", plan.axes.join(",")),
        (
            "max_ik_error_m",
            format!("{:e}", plan.joints.max_ik_error_m),
        ),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}
