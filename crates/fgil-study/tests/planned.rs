#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test
//! A planned text in closed loop: playback draws the font's strokes, the shipped MLP with the
//! PID writes it.

use fgil_core::blocks::pid::NnPidGains;
use fgil_core::runtime::UpperHold;
use fgil_plan::{plan_text, write_plan, PlanParams};
use fgil_study::metrics::chamfer_m;
use fgil_study::runs::{run, DriverSpec, RunRequest};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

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
        upper: upper.to_path_buf(),
        height_m: 0.01,
        driver,
        seed: 0,
        out_dir: out,
        log_timing: false,
    };
    run(&req, &AtomicBool::new(false)).unwrap()
}

#[test]
fn playback_of_a_plan_draws_the_text_and_the_mlp_writes_it() {
    let dir = tempfile::tempdir().unwrap();
    let plan = plan_text("HI 4", 0.03, 0.01, &PlanParams::default()).unwrap();
    let upper = write_plan(&plan, &dir.path().join("plan.mcap")).unwrap();
    let played = run_on(&upper, DriverSpec::Playback, dir.path().join("playback"));
    let ink = fgil_log::read::read_ink(&played.mcap)
        .unwrap()
        .board_points()
        .unwrap();
    let chamfer = chamfer_m(&ink, &font_points(&plan)).unwrap();
    assert!(chamfer <= 1e-3, "playback Chamfer {:.2} mm", chamfer * 1e3);
    let model =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/mlp/mlp.safetensors");
    let network = DriverSpec::Network {
        model,
        pid: Some(NnPidGains::PAPER),
        ood: Default::default(),
        hold: UpperHold::ChunkEnd,
    };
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
