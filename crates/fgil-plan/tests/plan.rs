#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test
//! The planned joint path against the planned nib path, the joint limits and the font.

use fgil_plan::{plan_text, write_plan, PlanParams};
use fgil_sim::frames::board_to_world;

/// The default arm's profile (the tests' arm).
fn x7() -> &'static fgil_core::robot::Profile {
    fgil_core::robot::Profile::default_ref()
}

/// At every 2 ms tick — the solved network steps and the interpolated ticks between them —
/// the forward kinematics of the planned angles puts the nib within 0.1 mm of the planned path.
#[test]
fn the_planned_angles_put_the_nib_on_the_planned_path() {
    let plan = plan_text(x7(), "HELLO 42", 0.02, 0.01, &PlanParams::default()).unwrap();
    let robot = x7().robot().unwrap();
    let n = x7().n_axes();
    let mut worst: f64 = 0.0;
    for (k, p) in plan.path.points.iter().enumerate() {
        let q = &plan.joints.theta_rad[k * n..(k + 1) * n];
        let nib = robot.forward_kinematics(q).unwrap().translation.vector;
        worst = worst.max((nib - board_to_world(&plan.board, p.uvz_m)).norm());
    }
    assert!(
        worst < 1e-4,
        "the nib is {:.3} mm off the path",
        worst * 1e3
    );
    assert!(plan.joints.max_ik_error_m < 1e-5);
}

/// No angle leaves its URDF limits, no velocity exceeds its URDF limit, the twist joint stays
/// locked and the gripper holds the pen.
#[test]
fn the_planned_angles_respect_every_limit() {
    let plan = plan_text(x7(), "WAVY 8", 0.03, 0.02, &PlanParams::default()).unwrap();
    let robot = x7().robot().unwrap();
    let joints = robot.joints();
    for (row, w) in plan
        .joints
        .theta_rad
        .chunks_exact(x7().n_axes())
        .zip(plan.joints.omega_rad_s.chunks_exact(x7().n_axes()))
    {
        for (i, (&q, &v)) in row.iter().zip(w).enumerate() {
            assert!(
                (joints[i].lower..=joints[i].upper).contains(&q),
                "axis {i}: {q}"
            );
            assert!(v.abs() <= joints[i].velocity, "axis {i}: {v} rad/s");
        }
        assert_eq!(row[x7().locked()[0].0], x7().locked()[0].1);
        assert_eq!(row[x7().gripper_axis()], x7().grip_position());
    }
}

/// Text too large to reach is refused before anything is written, naming the character and
/// where it is on the board; a bad character height and an unknown glyph too.
#[test]
fn text_out_of_reach_is_refused_with_where() {
    let refused = |text: &str, h: f64| match plan_text(x7(), text, h, 0.0, &PlanParams::default()) {
        Ok(_) => panic!("{text:?} at {h} m was planned"),
        Err(e) => e.to_string(),
    };
    let e = refused("HELLO WORLD", 0.1);
    assert!(
        e.contains("character 'H' (#1)") && e.contains("(u, v) = (") && e.contains("mm"),
        "{e}"
    );
    let e = refused("HI", 0.5);
    assert!(e.contains("character height 500.0 mm"), "{e}");
    let e = refused("H?", 0.02);
    assert!(e.contains("'?'"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    let plan = plan_text(x7(), "HI", 0.02, 0.0, &PlanParams::default()).unwrap();
    assert!(write_plan(&plan, x7(), &dir.path().join("plan.txt")).is_err());
    let out = write_plan(&plan, x7(), &dir.path().join("plan.mcap")).unwrap();
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "{out:?} only"
    );
}
