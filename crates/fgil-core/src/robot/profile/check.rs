//! A profile's validation: every value in its range, the roles consistent, the servo map
//! without clashes, the URDF's joints the axes in order. Each refusal names its key.

use super::{AxisProfile, AxisRole, Profile};
use crate::robot::servo_model::PULSES_PER_REV;

/// A refusal: the key (`axes[3].kp_per_s2`) and why.
pub(super) type Refusal = (String, String);

/// Most axes a profile may have (the runtime's shapes are sized from it).
pub const MAX_AXES: usize = 16;

fn positive(key: &str, v: f64) -> Result<(), Refusal> {
    match v.is_finite() && v > 0.0 {
        true => Ok(()),
        false => Err((key.into(), format!("{v} must be finite and > 0"))),
    }
}

fn non_negative(key: &str, v: f64) -> Result<(), Refusal> {
    match v.is_finite() && v >= 0.0 {
        true => Ok(()),
        false => Err((key.into(), format!("{v} must be finite and >= 0"))),
    }
}

fn finite(key: &str, v: f64) -> Result<(), Refusal> {
    match v.is_finite() {
        true => Ok(()),
        false => Err((key.into(), format!("{v} must be finite"))),
    }
}

/// Every check of a parsed profile, the URDF's last.
pub(super) fn validate(p: &Profile) -> Result<(), Refusal> {
    let name_ok = !p.name.is_empty()
        && p.name
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
    if !name_ok {
        return Err((
            "name".into(),
            format!("{:?} must be lowercase letters, digits and _", p.name),
        ));
    }
    if p.axes.is_empty() || p.axes.len() > MAX_AXES {
        return Err((
            "axes".into(),
            format!("{} axes: a profile has 1 to {MAX_AXES}", p.axes.len()),
        ));
    }
    positive("torque_constant_scale", p.torque_constant_scale)?;
    non_negative("pen_mass_kg", p.pen_mass_kg)?;
    let m = p.command_limit_margin_rad;
    if !(m.is_finite() && (0.0..0.5).contains(&m)) {
        return Err((
            "command_limit_margin_rad".into(),
            format!("{m} must be within [0, 0.5) rad"),
        ));
    }
    check_sections(p)?;
    for (i, a) in p.axes.iter().enumerate() {
        check_axis(&format!("axes[{i}]"), a)?;
    }
    check_roles_and_servos(p)?;
    check_urdf(p)
}

fn check_sections(p: &Profile) -> Result<(), Refusal> {
    let s = &p.safety;
    positive("safety.tracking_error_rad", s.tracking_error_rad)?;
    positive(
        "safety.command_tracking_error_rad",
        s.command_tracking_error_rad,
    )?;
    positive("safety.max_saturated_secs", s.max_saturated_secs)?;
    positive("safety.saturation_window_secs", s.saturation_window_secs)?;
    if s.saturation_window_secs < s.max_saturated_secs {
        return Err((
            "safety.saturation_window_secs".into(),
            "must be >= max_saturated_secs".into(),
        ));
    }
    finite("board.base_z_m", p.board.base_z_m)?;
    positive("board.reach_m", p.board.reach_m)?;
    finite("board.center_xy_m[0]", p.board.center_xy_m[0])?;
    finite("board.center_xy_m[1]", p.board.center_xy_m[1])
}

fn check_axis(key: &str, a: &AxisProfile) -> Result<(), Refusal> {
    let k = |f: &str| format!("{key}.{f}");
    positive(&k("nominal_inertia_kgm2"), a.nominal_inertia_kgm2)?;
    positive(&k("kp_per_s2"), a.kp_per_s2)?;
    positive(&k("kd_per_s"), a.kd_per_s)?;
    non_negative(&k("kf"), a.kf)?;
    positive(&k("observer_cutoff_rad_s"), a.observer_cutoff_rad_s)?;
    non_negative(&k("viscous_nms_per_rad"), a.viscous_nms_per_rad)?;
    positive(&k("velocity_limit_rad_s"), a.velocity_limit_rad_s)?;
    let (needs, forbids): (&[&str], &[&str]) = match a.role {
        AxisRole::Arm => (
            &["ik_seed_rad", "park_rad"],
            &["locked_angle_rad", "grip_rad", "grip_m"],
        ),
        AxisRole::Locked => (
            &["locked_angle_rad"],
            &["grip_rad", "grip_m", "ik_seed_rad", "park_rad"],
        ),
        // Its grip_rad or grip_m, by its joint's kind: checked against the URDF.
        AxisRole::Gripper => (&[], &["locked_angle_rad", "ik_seed_rad", "park_rad"]),
    };
    let value = |f: &str| match f {
        "ik_seed_rad" => a.ik_seed_rad,
        "park_rad" => a.park_rad,
        "locked_angle_rad" => a.locked_angle_rad,
        "grip_m" => a.grip_m,
        _ => a.grip_rad,
    };
    for f in needs {
        finite(
            &k(f),
            value(f).ok_or_else(|| (k(f), format!("a {:?} axis needs it", a.role)))?,
        )?;
    }
    if let Some(f) = forbids.iter().find(|f| value(f).is_some()) {
        return Err((k(f), format!("a {:?} axis has none", a.role)));
    }
    for (f, v) in [("ik_seed_rad", a.ik_seed_rad), ("park_rad", a.park_rad)] {
        if let Some(v) = v {
            finite(&k(f), v)?;
        }
    }
    for (f, v) in [("grip_rad", a.grip_rad), ("grip_m", a.grip_m)] {
        if let Some(v) = v {
            finite(&k(f), v)?;
        }
    }
    if let Some(e) = &a.excitation {
        finite(&k("excitation.center_offset_rad"), e.center_offset_rad)?;
        non_negative(&k("excitation.amplitude_rad"), e.amplitude_rad)?;
        if !(e.frequency_hz.is_finite() && (0.0..=5.0).contains(&e.frequency_hz)) {
            return Err((
                k("excitation.frequency_hz"),
                format!("{} must be within [0, 5] Hz", e.frequency_hz),
            ));
        }
    }
    check_servo(&k("servo"), a)
}

fn check_servo(key: &str, a: &AxisProfile) -> Result<(), Refusal> {
    let s = &a.servo;
    let k = |f: &str| format!("{key}.{f}");
    if s.id > 252 {
        return Err((
            k("id"),
            format!("{} must be 0..=252 (253 and up are the protocol's)", s.id),
        ));
    }
    if s.direction != 1 && s.direction != -1 {
        return Err((k("direction"), format!("{} must be 1 or -1", s.direction)));
    }
    let pulses = 0..PULSES_PER_REV as i32;
    if !pulses.contains(&s.zero_pulse) {
        return Err((
            k("zero_pulse"),
            format!("{} must be within 0..{PULSES_PER_REV}", s.zero_pulse),
        ));
    }
    let [lo, hi] = s.position_limits_pulse;
    if !(pulses.contains(&lo) && pulses.contains(&hi) && lo < hi) {
        return Err((
            k("position_limits_pulse"),
            format!("[{lo}, {hi}] must be increasing within 0..{PULSES_PER_REV}"),
        ));
    }
    if let Some(r) = s.linkage_m_per_rad {
        positive(&k("linkage_m_per_rad"), r)?;
    }
    let max = s.model.default_current_limit_raw();
    if s.goal_current_clamp_raw == 0 || s.goal_current_clamp_raw > max {
        return Err((
            k("goal_current_clamp_raw"),
            format!(
                "{} must be 1..={max} (the {}'s Current Limit)",
                s.goal_current_clamp_raw,
                s.model.name()
            ),
        ));
    }
    Ok(())
}

/// The keys a joint's kind asks for: a prismatic axis's servo drives it through a linkage and
/// a prismatic gripper grips at an opening in m; a revolute one has neither.
fn check_joint_kind(key: &str, a: &AxisProfile, prismatic: bool) -> Result<(), Refusal> {
    let kind = if prismatic { "prismatic" } else { "revolute" };
    let (grip, wrong) = match prismatic {
        true => ("grip_m", "grip_rad"),
        false => ("grip_rad", "grip_m"),
    };
    let has_linkage = a.servo.linkage_m_per_rad.is_some();
    if has_linkage != prismatic {
        let why = match prismatic {
            true => format!(
                "joint {:?} is prismatic: its servo needs a linkage",
                a.joint
            ),
            false => format!(
                "joint {:?} is revolute: its servo drives it directly",
                a.joint
            ),
        };
        return Err((format!("{key}.servo.linkage_m_per_rad"), why));
    }
    let (wanted, other) = match prismatic {
        true => (a.grip_m, a.grip_rad),
        false => (a.grip_rad, a.grip_m),
    };
    match (a.role, wanted, other) {
        (_, _, Some(_)) => Err((
            format!("{key}.{wrong}"),
            format!("joint {:?} is {kind}: its grip is {grip}", a.joint),
        )),
        (AxisRole::Gripper, None, None) => Err((
            format!("{key}.{grip}"),
            format!("the gripper on {kind} joint {:?} needs it", a.joint),
        )),
        _ => Ok(()),
    }
}

fn check_roles_and_servos(p: &Profile) -> Result<(), Refusal> {
    let grippers = p.axes_with(AxisRole::Gripper).len();
    if grippers != 1 {
        return Err((
            "axes".into(),
            format!("{grippers} axes have role \"gripper\": a profile has one (it holds the pen)"),
        ));
    }
    if p.nib_axes().is_empty() {
        return Err((
            "axes".into(),
            "no axis has role \"arm\": nothing places the nib".into(),
        ));
    }
    if let Some(&second) = p.axes_with(AxisRole::Locked).get(1) {
        let why = "a second locked axis: the controller holds one (the CRANE-X7's twist)";
        return Err((format!("axes[{second}].role"), why.into()));
    }
    if p.gripper_axis() + 1 != p.axes.len() {
        let why =
            "the gripper must be the last axis (the RFOB's nib force is over the axes before it)";
        return Err((format!("axes[{}].role", p.gripper_axis()), why.into()));
    }
    for (i, a) in p.axes.iter().enumerate() {
        if let Some(j) = p.axes[..i].iter().position(|b| b.joint == a.joint) {
            return Err((
                format!("axes[{i}].joint"),
                format!("{:?} is axes[{j}]'s too", a.joint),
            ));
        }
        if let Some(j) = p.axes[..i].iter().position(|b| b.servo.id == a.servo.id) {
            return Err((
                format!("axes[{i}].servo.id"),
                format!("{} is axes[{j}]'s too", a.servo.id),
            ));
        }
    }
    Ok(())
}

fn check_urdf(p: &Profile) -> Result<(), Refusal> {
    let robot = p.robot().map_err(|e| ("urdf".to_string(), e.to_string()))?;
    for (i, (a, j)) in p.axes.iter().zip(robot.joints()).enumerate() {
        check_joint_kind(&format!("axes[{i}]"), a, j.prismatic)?;
    }
    match crate::robot::pen_urdf::pen_mass_kg(&p.urdf_text) {
        Some(m) if (m - p.pen_mass_kg).abs() <= 1e-9 => Ok(()),
        Some(m) => Err((
            "pen_mass_kg".into(),
            format!(
                "{} kg, but the URDF's pen_link weighs {m} kg",
                p.pen_mass_kg
            ),
        )),
        None => Err((
            "urdf".into(),
            "has no pen_link with a <mass>: the pen the arm writes with".into(),
        )),
    }
}
