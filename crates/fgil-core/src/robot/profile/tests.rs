#![allow(clippy::unwrap_used)]
use super::*;

const TOML: &str = include_str!("../../../../../assets/robots/crane_x7/profile.toml");
const URDF: &str = include_str!("../../../../../assets/robots/crane_x7/crane_x7_pen.urdf");

/// The built-in CRANE-X7 profile holds what the runtime ran on before profiles: 8 axes, J3
/// locked at 0, the hand the gripper, the lab's gains and the goal-current clamps as torques.
#[test]
fn the_crane_x7_profile_is_the_arm_the_study_ran_on() {
    let p = Profile::default_robot();
    assert_eq!(p.name, "crane_x7");
    assert_eq!(p.n_axes(), 8);
    assert_eq!(p.learned_axes(), [0, 1, 3, 4, 5, 6, 7]);
    assert_eq!(p.nib_axes(), [0, 1, 3, 4, 5, 6]);
    assert_eq!(p.locked(), [(2, 0.0)]);
    assert_eq!((p.gripper_axis(), p.grip_position()), (7, 0.2));
    assert_eq!(
        p.ik_seed_rad(),
        [0.0, -0.35, 0.0, -2.2, 0.0, -0.6, 0.0, 0.2]
    );
    assert_eq!(p.park_rad(), [0.0, 0.0, 0.0, -1.57, 0.0, -1.5, 0.0, 0.2]);
    let tau = p.torque_limits_nm();
    // 526 × 2.69 mA × 1.783 N·m/A × 1.3 and 1006 × 2.69 mA × 2.409 × 1.3
    assert!(
        (tau[0] - 3.2797).abs() < 1e-3 && (tau[1] - 8.4749).abs() < 1e-3,
        "{tau:?}"
    );
    assert_eq!(p.per_axis(|a| a.kp_per_s2)[2], 961.0);
    assert_eq!(p.robot().unwrap().n_dof(), 8);
    assert_eq!(Profile::parse("<test>", TOML, URDF).unwrap(), p);
}

fn refused(edit: impl Fn(&str) -> String) -> String {
    Profile::parse("<test>", &edit(TOML), URDF)
        .unwrap_err()
        .to_string()
}

/// A bad file is refused with the key that is wrong.
#[test]
fn every_refusal_names_its_key() {
    let first_axis = |s: &str, from: &str, to: &str| {
        let at = s.find("[[axes]]").unwrap();
        format!("{}{}", &s[..at], s[at..].replacen(from, to, 1))
    };
    let cases: Vec<(String, &str)> = vec![
        (
            refused(|s| s.replace("pen_mass_kg = 0.02", "pen_mass_kg = 0.02\nspeed = 1")),
            "speed",
        ),
        (
            refused(|s| first_axis(s, "kp_per_s2 = 256.0", "kp_per_s2 = -256.0")),
            "axes[0].kp_per_s2",
        ),
        (
            refused(|s| first_axis(s, "direction = 1,", "direction = 2,")),
            "axes[0].servo.direction",
        ),
        (
            refused(|s| first_axis(s, "\"XM430-W350\"", "\"XM999\"")),
            "XM999",
        ),
        (
            refused(|s| first_axis(s, "id = 2,", "id = 3,")),
            "axes[1].servo.id",
        ),
        (
            refused(|s| s.replace("role = \"gripper\"", "role = \"arm\"")),
            "axes",
        ),
        (
            refused(|s| s.replace("pen_mass_kg = 0.02", "pen_mass_kg = 0.05")),
            "pen_mass_kg",
        ),
        (
            refused(|s| s.replace("tool_link = \"pen_nib_link\"", "tool_link = \"nib\"")),
            "urdf",
        ),
        (
            refused(|s| s.replace("tool_link = \"pen_nib_link\"\n", "")),
            "tool_link",
        ),
        (
            refused(|s| first_axis(s, "ik_seed_rad = 0.0\n", "")),
            "axes[0].ik_seed_rad",
        ),
        (
            refused(|s| s.replace("reach_m = 0.5", "reach_m = 0.0")),
            "board.reach_m",
        ),
        (
            refused(|s| {
                s.replace(
                    "saturation_window_secs = 0.5",
                    "saturation_window_secs = 0.01",
                )
            }),
            "safety.saturation_window_secs",
        ),
        (
            refused(|s| {
                first_axis(
                    s,
                    "goal_current_clamp_raw = 526",
                    "goal_current_clamp_raw = 5000",
                )
            }),
            "axes[0].servo.goal_current_clamp_raw",
        ),
        (
            refused(|s| {
                let second_arm = s.replacen(
                    "role = \"arm\"\n",
                    "role = \"locked\"\nlocked_angle_rad = 0.0\n",
                    1,
                );
                let at = second_arm.find("[[axes]]").unwrap();
                let (head, tail) = second_arm.split_at(at);
                format!(
                    "{head}{}",
                    tail.replacen("ik_seed_rad = 0.0\npark_rad = 0.0\n", "", 1)
                )
            }),
            "axes[2].role",
        ),
        (
            refused(|s| {
                s.replace(
                    "locked_angle_rad = 0.0\n",
                    "locked_angle_rad = 0.0\nik_seed_rad = 0.1\n",
                )
            }),
            "axes[2].ik_seed_rad",
        ),
        (
            refused(|s| first_axis(s, "kf = 0.70", "kf = \"high\"")),
            "kf",
        ),
        (refused(|s| first_axis(s, "id = 2,", "id = 999,")), "servo"),
    ];
    for (e, key) in cases {
        assert!(
            e.contains(key) && e.contains("robot profile <test>"),
            "{key}: {e}"
        );
    }
    // the line of a value's error is the value's own
    let e = refused(|s| first_axis(s, "kf = 0.70", "kf = \"high\""));
    let line = TOML[..TOML.find("kf = 0.70").unwrap()]
        .matches('\n')
        .count()
        + 1;
    assert!(e.contains(&format!("line {line}:")), "{e}");
    // the URDF's joints must be the axes in order
    let swapped = {
        let (a, b) = (
            "crane_x7_shoulder_fixed_part_pan_joint",
            "crane_x7_wrist_joint",
        );
        TOML.replace(a, "@").replace(b, a).replace('@', b)
    };
    let e = Profile::parse("<test>", &swapped, URDF)
        .unwrap_err()
        .to_string();
    assert!(e.contains("urdf") && e.contains("in that order"), "{e}");
}

/// A folder loads; its URDF must sit beside the profile; a name that is neither built in nor
/// a folder is refused listing the built-in ones.
#[test]
fn a_folder_is_a_profile() {
    let dir = std::env::temp_dir().join(format!("fgil-profile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("profile.toml"), TOML).unwrap();
    std::fs::write(dir.join("crane_x7_pen.urdf"), URDF).unwrap();
    assert_eq!(Profile::resolve(dir.to_str().unwrap()).unwrap().n_axes(), 8);
    std::fs::write(
        dir.join("profile.toml"),
        TOML.replace("urdf = \"crane_x7_pen.urdf\"", "urdf = \"../x.urdf\""),
    )
    .unwrap();
    let e = Profile::load(&dir).unwrap_err().to_string();
    assert!(
        e.contains("urdf: must be a file name beside the profile"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
    let e = Profile::resolve("no_such_arm").unwrap_err().to_string();
    assert!(
        e.contains("no built-in robot profile (built in: crane_x7, open_manipulator_x)"),
        "{e}"
    );
}

const OMX_TOML: &str = include_str!("../../../../../assets/robots/open_manipulator_x/profile.toml");
const OMX_URDF: &str =
    include_str!("../../../../../assets/robots/open_manipulator_x/open_manipulator_x_pen.urdf");

/// The second built-in arm: four arm axes, nothing locked, a prismatic gripper driven through
/// its linkage (its limit a force, its encoder step a length), the pen's axis held.
#[test]
fn the_open_manipulator_x_profile_has_a_linear_gripper() {
    let p = Profile::builtin("open_manipulator_x").unwrap();
    assert_eq!(p.n_axes(), 5);
    assert_eq!(p.learned_axes(), [0, 1, 2, 3, 4]);
    assert_eq!(p.nib_axes(), [0, 1, 2, 3]);
    assert!(p.locked().is_empty());
    assert_eq!((p.gripper_axis(), p.grip_position()), (4, -0.003));
    assert_eq!(p.pen_hold, PenHold::Axis);
    let tau = p.torque_limits_nm();
    // 526 × 2.69 mA × 1.783 N·m/A; the gripper's 200 × 2.69 mA × 1.783 / 0.011885 m/rad.
    assert!((tau[0] - 2.5229).abs() < 1e-3, "{tau:?}");
    assert!((tau[4] - 80.71).abs() < 0.1, "{tau:?}");
    let step = p.encoder_resolution();
    assert!((step[0] - std::f64::consts::TAU / 4096.0).abs() < 1e-15);
    assert!((step[4] - 0.011885 * std::f64::consts::TAU / 4096.0).abs() < 1e-15);
    assert!(p.robot().unwrap().joints()[4].prismatic);
    // the command margin is the servo's 0.02 rad, 0.24 mm of the gripper's 29 mm
    let margin = p.command_limit_margins();
    assert_eq!(margin[0], 0.02);
    assert!((margin[4] - 0.02 * 0.011885).abs() < 1e-15, "{margin:?}");
}

/// A prismatic axis's keys follow its joint: a linkage and an opening in m, never an angle.
#[test]
fn a_prismatic_axis_needs_its_linkage_and_an_opening() {
    let refused = |from: &str, to: &str| {
        Profile::parse("<omx>", &OMX_TOML.replace(from, to), OMX_URDF)
            .unwrap_err()
            .to_string()
    };
    let no_linkage = refused(", linkage_m_per_rad = 0.011885", "");
    assert!(
        no_linkage.contains("axes[4].servo.linkage_m_per_rad") && no_linkage.contains("prismatic"),
        "{no_linkage}"
    );
    let angle = refused("grip_m = -0.003", "grip_rad = 0.2");
    assert!(angle.contains("axes[4].grip_rad"), "{angle}");
    let revolute_linkage = refused(
        "goal_current_clamp_raw = 526 }",
        "goal_current_clamp_raw = 526, linkage_m_per_rad = 0.01 }",
    );
    assert!(
        revolute_linkage.contains("axes[0].servo.linkage_m_per_rad"),
        "{revolute_linkage}"
    );
    let none = refused("grip_m = -0.003\n", "");
    assert!(none.contains("axes[4].grip_m"), "{none}");
    let hold = refused("pen_hold = \"axis\"", "pen_hold = \"spin\"");
    assert!(hold.contains("pen_hold"), "{hold}");
}
