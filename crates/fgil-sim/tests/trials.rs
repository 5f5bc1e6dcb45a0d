#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test
//! Whole trials: force-free direct teaching, bilateral teleoperation, the RFOB against the
//! simulator's ground truth. Each test prints the figures it checks.

use fgil_log::TrialLog;
use fgil_sim::board::BoardParams;
use fgil_sim::operator::{OperatorParams, Variation};
use fgil_sim::plant::PlantParams;
use fgil_sim::scene::{prepare, run_trial, Mode, TrialSpec};
use fgil_sim::trial_summary::TrialSummary;
use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;

/// The default arm's profile (the tests' arm).
fn x7() -> &'static fgil_core::robot::Profile {
    fgil_core::robot::Profile::default_ref()
}

/// The second built-in arm: four joints and a prismatic gripper, the pen's axis held.
fn omx() -> fgil_core::robot::Profile {
    fgil_core::robot::Profile::builtin("open_manipulator_x").unwrap()
}

fn run(mode: Mode, strokes: Vec<Vec<[f64; 2]>>, operator: OperatorParams) -> TrialSummary {
    run_on(x7(), mode, strokes, operator)
}

fn run_on(
    profile: &fgil_core::robot::Profile,
    mode: Mode,
    strokes: Vec<Vec<[f64; 2]>>,
    operator: OperatorParams,
) -> TrialSummary {
    let spec = TrialSpec {
        profile: profile.clone(),
        mode,
        strokes,
        board: BoardParams::at_height(&profile.board, 0.01).unwrap(),
        operator,
        variation: Variation::none(),
        log_timing: false,
        plant: PlantParams::from_profile(profile),
    };
    let dir = tempfile::tempdir().unwrap();
    let mut log = TrialLog::create(&dir.path().join("t.mcap"), &BTreeMap::new()).unwrap();
    let p = prepare(&spec).unwrap();
    let s = run_trial(&spec, &p, &mut log, &AtomicBool::new(false)).unwrap();
    log.finish().unwrap();
    println!("{mode:?}: {s:?}");
    s
}

/// A slow 2 mm line: the nib presses almost still for ~2 s (steady contact).
fn press_and_hold() -> (Vec<Vec<[f64; 2]>>, OperatorParams) {
    let op = OperatorParams {
        speed_m_s: 0.001,
        tremor_m: 0.0,
        ..OperatorParams::default()
    };
    (vec![vec![[0.0, 0.0], [0.002, 0.0]]], op)
}

#[test]
fn rfob_reads_the_true_contact_force_within_15_percent() {
    let (strokes, op) = press_and_hold();
    // Bilateral only: in direct teaching the hand pushes the nib onto the board itself, so in
    // steady contact hand and board cancel and the follower's RFOB rightly reads ~0.
    {
        let mode = Mode::Bilateral;
        let s = run(mode, strokes, op);
        assert!(
            s.steady_ticks > 300,
            "{mode:?}: only {} steady ticks",
            s.steady_ticks
        );
        let err = (s.steady_rfob_normal_n - s.steady_true_normal_n).abs() / s.steady_true_normal_n;
        println!(
            "{mode:?}: RFOB {:.3} N vs true {:.3} N ({:.1} %)",
            s.steady_rfob_normal_n,
            s.steady_true_normal_n,
            100.0 * err
        );
        assert!(err < 0.15, "{mode:?}: RFOB off by {:.1} %", 100.0 * err);
    }
}

#[test]
fn bilateral_tracks_in_free_motion_and_balances_forces_in_contact() {
    let (strokes, op) = press_and_hold();
    let s = run(Mode::Bilateral, strokes, op);
    println!(
        "free-motion max |θ_l − θ_f| = {:.4} rad; contact |τ_l + τ_f| / |τ_f| = {:.3}",
        s.max_free_tracking_rad, s.action_reaction_residual
    );
    assert!(
        s.max_free_tracking_rad < 0.02,
        "tracking {:.4} rad",
        s.max_free_tracking_rad
    );
    assert!(
        s.action_reaction_residual < 0.2,
        "action–reaction residual {:.3}",
        s.action_reaction_residual
    );
}

#[test]
fn direct_teaching_draws_a_continuous_circle() {
    let s = run(
        Mode::DirectTeaching,
        fgil_font::shape_strokes("circle").unwrap(),
        OperatorParams::default(),
    );
    // 12.6 cm of circle at 4 cm/s is ~1570 ticks of pen-down.
    assert!(s.ink_ticks > 1300, "ink ticks {}", s.ink_ticks);
    assert!(
        s.peak_normal_n > 1.0 && s.peak_normal_n < 5.0,
        "peak {}",
        s.peak_normal_n
    );
}

/// The second arm (a folder of data, no code of its own) teaches and teleoperates as the
/// first does: a continuous circle taught by hand with the pen's axis held, a bilateral pair
/// that tracks in free motion and balances forces in contact, its RFOB reading the contact.
#[test]
fn the_second_arm_teaches_and_teleoperates() {
    let s = run_on(
        &omx(),
        Mode::DirectTeaching,
        fgil_font::shape_strokes("circle").unwrap(),
        OperatorParams::default(),
    );
    assert!(s.ink_ticks > 1300, "ink ticks {}", s.ink_ticks);
    assert!(
        s.peak_normal_n > 1.0 && s.peak_normal_n < 5.0,
        "peak {}",
        s.peak_normal_n
    );
    let (strokes, op) = press_and_hold();
    let s = run_on(&omx(), Mode::Bilateral, strokes, op);
    let err = (s.steady_rfob_normal_n - s.steady_true_normal_n).abs() / s.steady_true_normal_n;
    println!(
        "second arm: free-motion max |θ_l − θ_f| = {:.4} rad; contact residual {:.3}; \
         RFOB {:.3} N vs true {:.3} N",
        s.max_free_tracking_rad,
        s.action_reaction_residual,
        s.steady_rfob_normal_n,
        s.steady_true_normal_n
    );
    assert!(s.steady_ticks > 300, "only {} steady ticks", s.steady_ticks);
    assert!(
        s.max_free_tracking_rad < 0.02,
        "tracking {:.4} rad",
        s.max_free_tracking_rad
    );
    assert!(
        s.action_reaction_residual < 0.2,
        "residual {:.3}",
        s.action_reaction_residual
    );
    assert!(err < 0.15, "RFOB off by {:.1} %", 100.0 * err);
}
