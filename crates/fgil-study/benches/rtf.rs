#![allow(clippy::unwrap_used)] // benchmark code
//! Real-time factor of the simulation: one arm (direct teaching: force-free control, observers,
//! operator, pen contact) and two arms (bilateral teleoperation), each drawing the circle,
//! with the mimic finger welded (the default) and coupled (the baseline, one DoF more), in the
//! same run. Run: `cargo bench -p fgil-study --bench rtf`.

use fgil_core::session::RunSettings;
use fgil_log::TrialLog;
use fgil_sim::board::BoardParams;
use fgil_sim::operator::{OperatorParams, Variation};
use fgil_sim::plant::{MimicMode, PlantParams};
use fgil_sim::scene::{prepare, run_trial, Mode, TrialSpec};
use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// The default arm's profile (the tests' arm).
fn x7() -> &'static fgil_core::robot::Profile {
    fgil_core::robot::Profile::default_ref()
}

fn main() {
    let dir = tempfile::tempdir().unwrap();
    println!("| setup | mimic finger | simulated [s] | wall median of 7 [s] | real-time factor |");
    println!("|---|---|---:|---:|---:|");
    let modes = [
        (MimicMode::Rigid, "welded (default)"),
        (MimicMode::Coupled, "coupled"),
    ];
    for ((mode, label), (mimic, mimic_label)) in [
        (
            Mode::DirectTeaching,
            "one arm + pen contact + control + log",
        ),
        (Mode::Bilateral, "two arms (bilateral) + pen contact + log"),
    ]
    .into_iter()
    .flat_map(|m| modes.map(|x| (m, x)))
    {
        let spec = TrialSpec {
            profile: x7().clone(),
            mode,
            strokes: fgil_font::shape_strokes("circle").unwrap(),
            board: BoardParams::at_height(&x7().board, 0.0).unwrap(),
            operator: OperatorParams::default(),
            variation: Variation::none(),
            log_timing: true,
            plant: PlantParams {
                mimic,
                ..PlantParams::from_profile(x7())
            },
        };
        let prepared = prepare(&spec).unwrap();
        let mut walls = Vec::new();
        let mut secs = 0.0;
        for _ in 0..7 {
            let mut log = TrialLog::create(&dir.path().join("b.mcap"), &BTreeMap::new()).unwrap();
            let t0 = Instant::now();
            let s = run_trial(&spec, &prepared, &mut log, &AtomicBool::new(false)).unwrap();
            log.finish().unwrap();
            walls.push(t0.elapsed().as_secs_f64());
            secs = s.secs;
        }
        walls.sort_by(f64::total_cmp);
        let w = walls[walls.len() / 2];
        println!(
            "| {label} | {mimic_label} | {secs:.2} | {w:.4} | {:.0}× |",
            secs / w
        );
    }
    autonomous(dir.path());
}

/// Sim in the loop: physics + observers + the runtime (network every 20 ms) + controller +
/// logging, on the circle, for playback and for the shipped paper-size MLP ± PID.
fn autonomous(dir: &std::path::Path) {
    use fgil_study::runs::{run, DriverSpec, RunRequest};
    use fgil_study::session::{run_job, Drawing, TrialJob};
    let upper = dir.join("upper.mcap");
    let job =
        TrialJob::direct_teaching(x7(), Drawing::Shape("circle".into()), 0.0, 0, upper.clone());
    run_job(&job, &AtomicBool::new(false)).unwrap();
    let model = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/models/mlp/mlp.safetensors");
    let mut drivers = vec![(
        "playback (position control)",
        (DriverSpec::Playback, RunSettings::paper()),
    )];
    if model.exists() {
        for (label, pid) in [
            ("paper MLP, no PID", None),
            (
                "paper MLP + PID",
                Some(fgil_core::blocks::pid::PAPER_PID_GAINS),
            ),
        ] {
            let settings = RunSettings {
                pid,
                ..RunSettings::paper()
            };
            let driver = DriverSpec::Network {
                model: model.clone(),
            };
            drivers.push((label, (driver, settings)));
        }
    } else {
        println!(
            "(no shipped model at {}: network rows skipped)",
            model.display()
        );
    }
    println!();
    println!("| autonomous, one arm | simulated [s] | wall median of 5 [s] | real-time factor | tick p99 [µs] |");
    println!("|---|---:|---:|---:|---:|");
    for (label, driver) in drivers {
        let mut walls = Vec::new();
        let (mut secs, mut p99) = (0.0, 0.0);
        for i in 0..5 {
            let req = RunRequest {
                profile: x7().clone(),
                upper: upper.clone(),
                height_m: 0.0,
                driver: driver.0.clone(),
                settings: driver.1,
                weights: Default::default(),
                seed: 0,
                out_dir: dir.join(format!("auto{i}")),
                log_timing: true,
            };
            let t0 = Instant::now();
            let o = run(&req, None, &AtomicBool::new(false)).unwrap();
            walls.push(t0.elapsed().as_secs_f64());
            secs = o.summary.run.secs;
            p99 = o.summary.run.timing.p99_us;
        }
        walls.sort_by(f64::total_cmp);
        let w = walls[walls.len() / 2];
        println!(
            "| {label} | {secs:.2} | {w:.4} | {:.0}× | {p99:.0} |",
            secs / w
        );
    }
    if model.exists() {
        evaluation(dir, &upper, &model);
    }
}

/// Evaluation rollouts (no log, no overlay, scored in memory): one alone, 32 in one lockstep
/// batch, and two batches of 32 on two threads, against the logged run of the same rollout
/// (`runs::run`: log, overlay, summary.json) as the baseline. Seven rounds, each timing all
/// four in turn; the real-time factors are medians over the rounds, the ratios are taken
/// round by round (this machine's speed drifts). Wall time from the files on disk to the
/// scores.
fn evaluation(dir: &std::path::Path, upper: &std::path::Path, model: &std::path::Path) {
    use fgil_study::evaluate::{evaluate, BatchOptions, Rollout};
    use fgil_study::runs::run;
    let logged = logged_request(dir, upper, model);
    let cases = [
        ("one evaluation rollout", 1, 1, 1),
        ("32 rollouts, one lockstep batch, one thread", 32, 32, 1),
        ("64 rollouts, two batches of 32 on two threads", 64, 32, 2),
    ];
    let mut rtf = vec![Vec::new(); cases.len() + 1];
    let mut ratio = vec![Vec::new(); cases.len()];
    for _ in 0..7 {
        let t0 = Instant::now();
        let secs = run(&logged, None, &AtomicBool::new(false))
            .unwrap()
            .summary
            .run
            .secs;
        let base = secs / t0.elapsed().as_secs_f64();
        rtf[0].push(base);
        for (i, &(_, n, batch, threads)) in cases.iter().enumerate() {
            let rollouts: Vec<Rollout> = (0..n)
                .map(|s| Rollout::paper(upper.to_path_buf(), 0.0, s))
                .collect();
            let opts = BatchOptions {
                batch,
                threads,
                ..BatchOptions::default()
            };
            let t0 = Instant::now();
            let out = evaluate((x7(), model), &rollouts, opts, &AtomicBool::new(false)).unwrap();
            let secs: f64 = out.iter().map(|o| o.as_ref().unwrap().run.secs).sum();
            let r = secs / t0.elapsed().as_secs_f64();
            rtf[i + 1].push(r);
            ratio[i].push(r / base);
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!();
    println!("| paper MLP + PID, circle (4.7 s) | aggregate real-time factor, median of 7 | ratio to the logged run, median of 7 |");
    println!("|---|---:|---:|");
    println!(
        "| logged run (`run`: log, overlay, summary.json), the baseline | {:.0}× | 1 |",
        median(&mut rtf[0])
    );
    for (i, (label, ..)) in cases.iter().enumerate() {
        let (r, q) = (median(&mut rtf[i + 1]), median(&mut ratio[i]));
        println!("| {label} | {r:.0}× | {q:.2} |");
    }
}

/// The user-facing run of the circle (paper MLP + PID, log, overlay, summary.json).
fn logged_request(
    dir: &std::path::Path,
    upper: &std::path::Path,
    model: &std::path::Path,
) -> fgil_study::runs::RunRequest {
    fgil_study::runs::RunRequest {
        profile: x7().clone(),
        upper: upper.to_path_buf(),
        height_m: 0.0,
        driver: fgil_study::runs::DriverSpec::Network {
            model: model.to_path_buf(),
        },
        settings: RunSettings::paper(),
        weights: Default::default(),
        seed: 0,
        out_dir: dir.join("logged"),
        log_timing: true,
    }
}
