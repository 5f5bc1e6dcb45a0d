//! `fgil-sim demo`: the main job for a newcomer.

use crate::signals::stop_flag;
use anyhow::{Context, Result};
use fgil_core::robot::Profile;
use fgil_core::session::RunSettings;
use fgil_study::runs::{DriverSpec, RunRequest};
use fgil_study::session::{render, run_job, Drawing, TrialJob};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// Teaches "ABCD" at h = 1 cm, writes it with the MLP without and with PID, prints the table.
pub fn demo(p: &Profile, out: PathBuf, mlp: PathBuf) -> Result<()> {
    let t0 = std::time::Instant::now();
    let stop = stop_flag()?;
    // the flag is --mlp and every row says "MLP": another kind is refused, not mislabelled
    fgil_study::experiment::expect_kind(p, &mlp, fgil_core::nn::Architecture::Mlp, "--mlp")
        .with_context(|| {
            format!(
                "the demo's model {} (retrain: see assets/models/README.md)",
                mlp.display()
            )
        })?;
    let upper = teach_abcd(p, &out, &stop)?;
    // the network alone, the default preset's PID and the paper's
    let alone = RunSettings {
        pid: None,
        ..RunSettings::fgil()
    };
    let runs: [(String, &str, RunSettings); 3] = [
        ("without PID".into(), "mlp", alone),
        (
            label("with PID", RunSettings::fgil()),
            "mlp_pid",
            RunSettings::fgil(),
        ),
        (
            label("with the paper's PID", RunSettings::paper()),
            "mlp_pid_paper",
            RunSettings::paper(),
        ),
    ];
    let outputs = std::thread::scope(|s| {
        let handles: Vec<_> = runs
            .iter()
            .map(|(_, dir, settings)| {
                let req = RunRequest {
                    profile: p.clone(),
                    upper: upper.clone(),
                    height_m: HEIGHT_M,
                    driver: DriverSpec::Network { model: mlp.clone() },
                    settings: *settings,
                    weights: Default::default(),
                    seed: 0,
                    out_dir: out.join(dir),
                    log_timing: true,
                };
                let stop = &stop;
                std::thread::Builder::new()
                    .spawn_scoped(s, move || fgil_study::runs::run(&req, None, stop))
                    .context("cannot start a demo run's thread")
            })
            .collect::<Result<Vec<_>>>()?;
        Ok::<_, anyhow::Error>(
            handles
                .into_iter()
                .map(|h| h.join().map_err(|_| anyhow::anyhow!("a demo run panicked")))
                .collect::<Vec<_>>(),
        )
    })?;
    say!("\nMLP on the unseen board height h = 1 cm, \"ABCD\" (upper layer: the teaching above)\n");
    say!("| run | IoU | Chamfer [mm] | x RMSE [mm] | ink coverage | tick p99 [µs] | overlay |");
    say!("|---|---:|---:|---:|---:|---:|---|");
    for ((label, _, _), o) in runs.iter().zip(outputs) {
        print_row(label, &o??);
    }
    say!(
        "\n{:.1} s; logs and summary.json files under {}",
        t0.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

/// "`what` (Kp …, Ki …, Kd …, on …)" of a preset's PID.
fn label(what: &str, s: RunSettings) -> String {
    let g = s.pid.unwrap_or(fgil_core::blocks::pid::PAPER_PID_GAINS);
    let on = match s.pid_feedback {
        fgil_core::runtime::PidFeedback::Measured => "the measured state",
        fgil_core::runtime::PidFeedback::Prediction => "the prediction",
    };
    format!(
        "{what} (Kp {}, Ki {}, Kd {}, on {on})",
        g.kp_rad_per_rad, g.ki_per_s, g.kd_secs
    )
}

/// The demo's board height, unseen in the training data [m].
const HEIGHT_M: f64 = 0.01;

/// The upper layer: "ABCD" taught by direct teaching at [`HEIGHT_M`], with its PNG.
fn teach_abcd(p: &Profile, out: &Path, stop: &AtomicBool) -> Result<PathBuf> {
    let upper = out.join("abcd_teach.mcap");
    let job = TrialJob::direct_teaching(
        p,
        Drawing::Text {
            text: "ABCD".into(),
            char_height_m: fgil_font::DEFAULT_CHAR_HEIGHT_M,
        },
        HEIGHT_M,
        0,
        upper.clone(),
    );
    let taught = run_job(&job, stop)?;
    render(&upper, None, &upper.with_extension("png"))?;
    say!(
        "taught \"ABCD\" by direct teaching at h = 1 cm: {:.1} s, {}",
        taught.secs,
        upper.display()
    );
    Ok(upper)
}

fn print_row(label: &str, o: &fgil_study::runs::RunOutput) {
    let s = &o.summary;
    let opt = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.2}"));
    say!(
        "| MLP {label} | {:.3} | {} | {} | {:.2} | {:.1} | {} |",
        s.drawing.iou,
        opt(s.drawing.chamfer_mm),
        opt(s.x_rmse_mm),
        s.drawing.ink_coverage,
        s.run.timing.p99_us,
        o.png.display()
    );
    if let Some(f) = &s.run.fault {
        say!("  fault: {f}");
    }
}
