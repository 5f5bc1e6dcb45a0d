#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test
//! A planned text in closed loop: playback draws the font's strokes, the shipped MLP with the
//! PID writes it.

use fgil_core::session::RunSettings;
use fgil_plan::{plan_text, write_plan, PlanParams};
use fgil_study::metrics::chamfer_m;
use fgil_study::runs::{run, DriverSpec, RunRequest};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// The default arm's profile (the tests' arm).
fn x7() -> &'static fgil_core::robot::Profile {
    fgil_core::robot::Profile::default_ref()
}

/// The font's strokes sampled every 0.5 mm, board (u, v) [m].
fn font_points(plan: &fgil_plan::TextPlan) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    for (_, strokes) in &plan.chars {
        for s in strokes {
            for w in s.windows(2) {
                let len = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
                let n = (len / 5e-4).ceil().max(1.0) as usize;
                out.extend((0..=n).map(|i| {
                    let f = i as f64 / n as f64;
                    [
                        w[0][0] + (w[1][0] - w[0][0]) * f,
                        w[0][1] + (w[1][1] - w[0][1]) * f,
                    ]
                }));
            }
        }
    }
    out
}

fn run_on(upper: &Path, driver: DriverSpec, out: PathBuf) -> fgil_study::runs::RunOutput {
    let req = RunRequest {
        profile: x7().clone(),
        upper: upper.to_path_buf(),
        height_m: 0.01,
        driver,
        settings: RunSettings::paper(),
        weights: Default::default(),
        seed: 0,
        out_dir: out,
        log_timing: false,
    };
    run(&req, None, &AtomicBool::new(false)).unwrap()
}

#[test]
fn playback_of_a_plan_draws_the_text_and_the_mlp_writes_it() {
    let dir = tempfile::tempdir().unwrap();
    let plan = plan_text(x7(), "HI 4", 0.03, 0.01, &PlanParams::default()).unwrap();
    let upper = write_plan(&plan, x7(), &dir.path().join("plan.mcap")).unwrap();
    let played = run_on(&upper, DriverSpec::Playback, dir.path().join("playback"));
    let ink = fgil_log::read::read_ink(&played.mcap)
        .unwrap()
        .board_points()
        .unwrap();
    let chamfer = chamfer_m(&ink, &font_points(&plan)).unwrap();
    assert!(chamfer <= 1e-3, "playback Chamfer {:.2} mm", chamfer * 1e3);
    let model =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/mlp/mlp.safetensors");
    let network = DriverSpec::Network { model };
    let written = run_on(&upper, network, dir.path().join("mlp_pid"));
    let s = &written.summary;
    assert!(s.run.fault.is_none(), "{:?}", s.run.fault);
    // The shipped MLP + PID on planned text is measured in docs/planner.md; this bound only
    // says it writes (a network that does not follow lays ink far off, or none).
    let c = s.drawing.chamfer_mm.unwrap_or(f64::INFINITY);
    assert!(
        c < 5.0 && s.drawing.iou > 0.05,
        "MLP + PID: Chamfer {c:.2} mm, IoU {:.3}",
        s.drawing.iou
    );
}

/// An upper record whose metadata or numbers are not a drawing on this board (a tampered or
/// foreign log) is refused when read, naming what is wrong — not a crash, not garbage metrics.
#[test]
fn a_tampered_upper_record_is_refused_naming_the_value() {
    use fgil_log::{Topic, TrialLog};
    use std::collections::BTreeMap;
    let dir = tempfile::tempdir().unwrap();
    let good: [(&str, &str); 5] = [
        ("mode", "planned"),
        ("board_center_x_m", "0.3"),
        ("board_center_y_m", "0"),
        ("board_height_m", "0.01"),
        ("nib_width_m", "0.002"),
    ];
    let write = |name: &str, edit: (&str, &str), theta0: f64| -> PathBuf {
        let mut meta: BTreeMap<String, String> = good
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        meta.insert(edit.0.to_string(), edit.1.to_string());
        let path = dir.path().join(name);
        let mut log = TrialLog::create(&path, &meta).unwrap();
        for k in 0..5u64 {
            let mut q = x7().ik_seed_rad();
            q[0] = theta0;
            log.joints(
                Topic::FollowerJoints,
                k * 2_000_000,
                &x7().joint_names(),
                &q,
                &[0.0; 8],
                &[0.0; 8],
            )
            .unwrap();
            log.pose(k * 2_000_000, [0.3, 0.0, 0.06], [0.0, 0.0, 0.0, 1.0])
                .unwrap();
            log.ink(k * 2_000_000, [0.3, 0.0, 0.06]).unwrap();
        }
        log.finish().unwrap();
        path
    };
    let read = |p: &Path| {
        fgil_log::record::UpperRecord::read(p, x7())
            .map(|_| ())
            .map_err(|e| e.to_string())
    };
    assert_eq!(read(&write("ok.mcap", ("drawing", "x"), 0.0)), Ok(()));
    for (key, value, said) in [
        ("board_center_x_m", "1e9", "board_center_x_m"),
        ("board_center_y_m", "inf", "board_center_y_m"),
        ("board_height_m", "nan", "board_height_m"),
        ("nib_width_m", "0", "nib_width_m"),
        ("nib_width_m", "1e9", "nib_width_m"),
    ] {
        let e = read(&write("bad.mcap", (key, value), 0.0)).unwrap_err();
        assert!(e.contains(said), "{key} = {value}: {e}");
    }
    let e = read(&write("nan.mcap", ("drawing", "x"), f64::NAN)).unwrap_err();
    assert!(
        e.contains("follower_theta_rad") && e.contains("row 0"),
        "{e}"
    );
}

/// Issue 23: playback of "QUIZ 7" at h = 6 mm with run seed 5 swings the base joint into a
/// growing 2.5 Hz oscillation (docs/safety.md: J1's observers at 15 rad/s below its position
/// loop's 16 rad/s) and, unguarded, spent ~1 900 ticks at the torque limit while the pen swept
/// arcs across the board. The supervisor's tracking guard stops it; seed 2 runs clean.
#[test]
fn the_playback_runaway_of_a_planned_text_is_stopped_by_the_tracking_guard() {
    let dir = tempfile::tempdir().unwrap();
    let plan = plan_text(x7(), "QUIZ 7", 0.03, 0.006, &PlanParams::default()).unwrap();
    let upper = write_plan(&plan, x7(), &dir.path().join("plan.mcap")).unwrap();
    let playback = |seed: u64| {
        let req = RunRequest {
            profile: x7().clone(),
            upper: upper.clone(),
            height_m: 0.006,
            driver: DriverSpec::Playback,
            settings: RunSettings::paper(),
            weights: Default::default(),
            seed,
            out_dir: dir.path().join(format!("seed{seed}")),
            log_timing: false,
        };
        run(&req, None, &AtomicBool::new(false)).unwrap()
    };
    let out = playback(5);
    let runaway = out.summary;
    let fault = runaway.run.fault.clone().unwrap_or_default();
    assert!(
        fault.contains("tracking guard") && fault.contains("axis 0"),
        "{fault:?}"
    );
    assert_eq!(
        runaway.run.saturated_ticks, 0,
        "stopped before it saturated"
    );
    // the brake (a PD on the angles of the fault with the gravity model, not the DOB that
    // oscillates here) stops J1 within 0.1 s and holds it
    let t = fgil_log::read::read_trial(&out.mcap, Default::default()).unwrap();
    let omega = &t.columns["follower_omega_rad_s"].values;
    let n = x7().n_axes();
    let ticks = omega.len() / n;
    let j1_after = |from: usize| {
        (from..ticks)
            .map(|k| omega[k * n].abs())
            .fold(0.0, f64::max)
    };
    assert!(
        j1_after(ticks - 200) < 0.1,
        "J1 {} rad/s while braking",
        j1_after(ticks - 200)
    );
    let clean = playback(2).summary;
    assert_eq!(clean.run.fault, None);
    assert!(clean.drawing.iou > 0.3, "{}", clean.drawing.iou);
}
