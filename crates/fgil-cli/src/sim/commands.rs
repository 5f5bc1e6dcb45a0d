//! One function per subcommand: parse the units, build the request, run it, print.

use crate::args::*;
use crate::models::{shipped_model, Shipped};
use crate::signals::stop_flag;
use crate::sim::print::print_run;
use anyhow::{bail, Result};
use fgil_core::robot::Profile;
use fgil_core::session::RunSettings;
use fgil_sim::scene::Mode;
use fgil_sim::units::parse_length;
use fgil_study::experiment::{run_study, StudyConfig, Which};
use fgil_study::runs::{DriverSpec, RunRequest};
use fgil_study::session::{render, run_job, Drawing, TrialJob};

/// Runs the command of `cli` on the arm its `--robot` names (read and checked first).
pub fn run_command(cli: Cli) -> Result<()> {
    let p = &crate::models::robot_profile(&cli.robot)?;
    match cli.command {
        Command::Teach(a) => teach(p, a),
        Command::Collect(a) => collect(p, a),
        Command::Run(a) => run(p, a),
        Command::Playback(a) => playback(p, a),
        Command::Experiment(a) => experiment(p, a),
        Command::Demo(a) => {
            let mlp = a
                .mlp
                .map_or_else(|| shipped_model(p, Shipped::Mlp, "--mlp"), Ok)?;
            crate::sim::demo::demo(p, a.out, mlp)
        }
        Command::Plan(a) => crate::sim::write::plan(p, a),
        Command::Write(a) => crate::sim::write::write(p, a),
        Command::Analyze(a) => crate::sim::analyze::analyze(p, a),
        Command::Render(a) => {
            let options = fgil_log::read::ReadOptions {
                allow_truncated: a.allow_truncated,
            };
            fgil_study::session::render_with(&a.log, a.reference.as_deref(), &a.out, options)?;
            say!("{}", a.out.display());
            if let Some(r) = &a.reference {
                let m = fgil_study::session::compare_ink(&a.log, r, options)?;
                say!(
                    "against {}: IoU {:.3}, ink coverage {:.3}, Chamfer {}",
                    r.display(),
                    m.iou,
                    m.ink_coverage,
                    m.chamfer_mm
                        .map_or("— (no ink)".into(), |c| format!("{c:.2} mm"))
                );
            }
            Ok(())
        }
    }
}

fn teach(p: &Profile, a: TeachArgs) -> Result<()> {
    let drawing = match (a.text, a.shape) {
        (Some(text), None) => Drawing::Text {
            text,
            char_height_m: parse_length(&a.char_height)?,
        },
        (None, Some(s)) => Drawing::Shape(s),
        _ => bail!("give exactly one of --text or --shape"),
    };
    let job = TrialJob {
        profile: p.clone(),
        mode: Mode::DirectTeaching,
        drawing,
        height_m: parse_length(&a.board.height)?,
        seed: a.board.seed,
        out: a.out.clone(),
        log_timing: !a.board.no_timing,
    };
    let stop = stop_flag()?;
    let t0 = std::time::Instant::now();
    let s = run_job(&job, &stop)?;
    let png = a.out.with_extension("png");
    render(&a.out, None, &png)?;
    let wall_secs = t0.elapsed().as_secs_f64();
    say!(
        "{}: {:.1} s simulated in {wall_secs:.2} s ({:.0}× real time), {} ink ticks, peak nib force {:.2} N{}",
        a.out.display(), s.secs, s.secs / wall_secs, s.ink_ticks, s.peak_normal_n,
        if s.interrupted { " — interrupted, log closed" } else { "" }
    );
    say!("{}: the ink", png.display());
    // the log is kept (it shows what happened), but a stopped demonstration is not a success
    match &s.fault {
        Some(f) => bail!("the demonstration stopped on a fault: {f}"),
        None => Ok(()),
    }
}

fn run(p: &Profile, a: RunArgs) -> Result<()> {
    let settings = a.settings.settings()?; // refused before the model is looked for
    let model = match a.model {
        Some(m) => m,
        None => shipped_model(p, Shipped::Mlp, "--model")?,
    };
    autonomous(p, a.common, DriverSpec::Network { model }, settings)
}

fn playback(p: &Profile, a: PlaybackArgs) -> Result<()> {
    let settings = a.end.settings()?;
    autonomous(p, a.common, DriverSpec::Playback, settings)
}

/// One autonomous run of `driver` with `settings`, printed.
fn autonomous(
    p: &Profile,
    a: AutonomousArgs,
    driver: DriverSpec,
    settings: RunSettings,
) -> Result<()> {
    let req = RunRequest {
        profile: p.clone(),
        upper: a.upper,
        height_m: parse_length(&a.board.height)?,
        driver,
        settings,
        weights: Default::default(),
        seed: a.board.seed,
        out_dir: a.out,
        log_timing: !a.board.no_timing,
    };
    let stop = stop_flag()?;
    let out = fgil_study::runs::run(&req, None, &stop)?;
    print_run(&out);
    // a fault is not a success, as `fgil-hw run` says too: its outputs are kept, exit 1
    match &out.summary.run.fault {
        Some(f) => bail!("the run stopped on a fault: {f}"),
        None => Ok(()),
    }
}

fn experiment(p: &Profile, a: ExperimentArgs) -> Result<()> {
    let which = match a.which {
        WhichArg::Gains => vec![Which::Gains],
        WhichArg::Compare => vec![Which::Compare],
        WhichArg::Generalize => vec![Which::Generalize],
        WhichArg::All => vec![Which::Gains, Which::Compare, Which::Generalize],
    };
    let cfg = StudyConfig {
        profile: p.clone(),
        out: a.out.clone(),
        mlp: a
            .mlp
            .map_or_else(|| shipped_model(p, Shipped::Mlp, "--mlp"), Ok)?,
        lstm: match a.lstm {
            Some(path) => path,
            // Only `compare` runs the LSTM: the other experiments do not need one shipped.
            None if which.contains(&Which::Compare) => shipped_model(p, Shipped::Lstm, "--lstm")?,
            None => shipped_model(p, Shipped::Lstm, "--lstm").unwrap_or_default(),
        },
        runs: a.runs,
        threads: fgil_study::pool::threads_or_cores(a.jobs),
        weights: a.weights.precision(),
        settings: a.preset.settings(),
    };
    let t0 = std::time::Instant::now();
    let stop = stop_flag()?;
    let rows = run_study(&cfg, &which, &stop)?;
    say!(
        "{} runs in {:.0} s → {}",
        rows.len(),
        t0.elapsed().as_secs_f64(),
        a.out.join("results.md").display()
    );
    Ok(())
}

fn collect(p: &Profile, a: CollectArgs) -> Result<()> {
    let stop = stop_flag()?;
    let t0 = std::time::Instant::now();
    let (out, seed) = (&a.out, a.seed);
    let all = fgil_study::session::DatasetPart::all();
    let part = fgil_study::session::DatasetPart {
        shapes: a.shapes.unwrap_or(all.shapes),
        trials: a.trials,
    };
    part.validate()?; // before the directory is made
    let manifest = fgil_study::session::collect_part(
        (p, out),
        seed,
        &part,
        fgil_study::pool::threads_or_cores(a.jobs),
        &stop,
        &|n, total, e| {
            eprintln!(
                "[{n:>2}/{total}] {} ({:.1} s, {} ink ticks)",
                e.file, e.summary.secs, e.summary.ink_ticks
            );
        },
    )?;
    let total = fgil_study::session::dataset_part_jobs(p, out, seed, &part).len();
    say!(
        "{} of {total} trials in {:.1} s → {}{}",
        manifest.len(),
        t0.elapsed().as_secs_f64(),
        out.join("manifest.json").display(),
        if manifest.len() < total {
            " (incomplete: run the same command again to finish)"
        } else {
            ""
        }
    );
    Ok(())
}
