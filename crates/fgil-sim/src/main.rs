//! `fgil-sim`: the simulated CRANE-X7 writing on a whiteboard.

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use fgil_core::blocks::pid::NnPidGains;
use fgil_core::runtime::UpperHold;
use fgil_sim::runs::{DriverSpec, RunRequest};
use fgil_sim::scene::Mode;
use fgil_sim::session::{render, run_job, Drawing, TrialJob};
use fgil_sim::units::parse_length;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

/// `println!` that ignores a closed stdout (e.g. piped into `head`) instead of panicking.
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write;
        let _ = writeln!(std::io::stdout().lock(), $($t)*);
    }};
}

#[derive(Parser)]
#[command(
    name = "fgil-sim",
    version,
    about = "The CRANE-X7 in rapier writing on a whiteboard, logged to MCAP"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Record the paper's dataset: 5 lines and 2 circles at h = 0 and 2 cm, 5 bilateral
    /// teleoperation trials each (70 MCAP files) and manifest.json with the 56/14 split.
    Collect {
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Base seed of the human variation.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Worker threads (default: the available cores).
        #[arg(long)]
        jobs: Option<usize>,
    },
    /// Record one direct-teaching trial (the upper layer's trajectory) to FILE.mcap and its
    /// ink to FILE.png.
    Teach {
        /// Text to write in the stroke font (A–Z, 0–9, space).
        #[arg(long, conflicts_with = "shape", required_unless_present = "shape")]
        text: Option<String>,
        /// A shape: circle, circle-1, circle-2, line-1 … line-5.
        #[arg(long)]
        shape: Option<String>,
        /// Character height, with unit.
        #[arg(long, default_value = "3cm")]
        char_height: String,
        /// Board height h with unit (`1cm`, `10mm`, `0.01m`).
        #[arg(long)]
        height: String,
        /// Seed of the human variation.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Leave the wall-clock timing topic out, so the same seed gives a byte-identical file.
        #[arg(long)]
        no_timing: bool,
        /// Output MCAP file.
        #[arg(long)]
        out: PathBuf,
    },
    /// One autonomous run: the upper layer from a direct-teaching record, the network every
    /// 20 ms with the PID around it, the hybrid controller every 2 ms. Writes DIR/run.mcap,
    /// DIR/overlay.png and DIR/summary.json.
    Run {
        /// Weight file (from `python -m fgil.train`).
        #[arg(long)]
        model: PathBuf,
        /// Direct-teaching record (from `teach`): the upper layer.
        #[arg(long)]
        upper: PathBuf,
        /// Board height with unit (`1cm`).
        #[arg(long)]
        height: String,
        #[command(flatten)]
        pid: PidArgs,
        /// Slide the upper-layer input (always 10 steps ahead) instead of holding the chunk end.
        #[arg(long)]
        sliding: bool,
        /// A network input beyond this many training σ is out of distribution (logged on
        /// /runtime/event and counted in summary.json).
        #[arg(long, default_value_t = fgil_core::runtime::OodParams::DEFAULT_SIGMA)]
        ood_sigma: f64,
        /// Brake to a stop on the first out-of-distribution input instead of warning.
        #[arg(long)]
        ood_fault: bool,
        /// Seed of the run-to-run variation.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Leave the wall-clock timing topic out (byte-reproducible log).
        #[arg(long)]
        no_timing: bool,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// The "playback of direct teaching" baseline: the record's angles as position commands,
    /// no force control. Same outputs as `run`.
    Playback {
        /// Direct-teaching record.
        #[arg(long)]
        upper: PathBuf,
        /// Board height with unit.
        #[arg(long)]
        height: String,
        /// Seed of the run-to-run variation.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Leave the wall-clock timing topic out.
        #[arg(long)]
        no_timing: bool,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// The paper's experiments: PID gain sweeps, the comparison of methods, generalization to
    /// unseen characters and heights. Writes every run, results.md/.json and the figures.
    Experiment {
        /// gains, compare, generalize or all.
        #[arg(value_enum)]
        which: WhichArg,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// MLP weight file.
        #[arg(long, default_value = SHIPPED_MLP)]
        mlp: PathBuf,
        /// LSTM weight file.
        #[arg(long, default_value = SHIPPED_LSTM)]
        lstm: PathBuf,
        /// Runs (seeds) per cell of compare and generalize.
        #[arg(long, default_value_t = 5)]
        runs: u64,
        /// Worker threads (default: the available cores).
        #[arg(long)]
        jobs: Option<usize>,
    },
    /// The main job for a newcomer: teach "ABCD", write it with the shipped MLP at the unseen
    /// h = 1 cm without and with PID, print the IoU/Chamfer table; overlays and logs in DIR.
    Demo {
        /// Output directory.
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
        /// MLP weight file.
        #[arg(long, default_value = SHIPPED_MLP)]
        mlp: PathBuf,
    },
    /// Draw the ink of a log as a PNG, optionally black over a reference log's ink in cyan.
    Render {
        /// The log.
        log: PathBuf,
        /// A reference log drawn underneath in cyan.
        #[arg(long)]
        reference: Option<PathBuf>,
        /// Output PNG.
        #[arg(long)]
        out: PathBuf,
        /// Read a log without its summary (a killed run) up to its last complete chunk.
        #[arg(long)]
        allow_truncated: bool,
    },
}

const SHIPPED_MLP: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../assets/models/mlp/mlp.safetensors"
);
const SHIPPED_LSTM: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../assets/models/lstm/lstm.safetensors"
);

#[derive(Clone, Copy, clap::ValueEnum)]
enum WhichArg {
    Gains,
    Compare,
    Generalize,
    All,
}

fn threads(jobs: Option<usize>) -> usize {
    jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    })
}

fn demo(out: PathBuf, mlp: PathBuf) -> Result<()> {
    let t0 = std::time::Instant::now();
    let stop = stop_flag()?;
    fgil_sim::runs::load_lower(&mlp).with_context(|| {
        format!(
            "the demo's model {} (retrain: see assets/models/README.md)",
            mlp.display()
        )
    })?;
    let upper = out.join("abcd_teach.mcap");
    let job = TrialJob {
        mode: Mode::DirectTeaching,
        drawing: Drawing::Text {
            text: "ABCD".into(),
            char_height_m: 0.03,
        },
        height_m: 0.01,
        seed: 0,
        out: upper.clone(),
        log_timing: false,
    };
    let taught = run_job(&job, &stop)?;
    render(&upper, None, &upper.with_extension("png"))?;
    say!(
        "taught \"ABCD\" by direct teaching at h = 1 cm: {:.1} s, {}",
        taught.secs,
        upper.display()
    );
    let runs: Vec<(&str, Option<NnPidGains>)> = vec![
        ("without PID", None),
        ("with PID (Kp 2, Ki 0, Kd 0.2)", Some(NnPidGains::PAPER)),
    ];
    let outputs = std::thread::scope(|s| {
        let handles: Vec<_> = runs
            .iter()
            .enumerate()
            .map(|(i, (_, pid))| {
                let req = RunRequest {
                    upper: upper.clone(),
                    height_m: 0.01,
                    driver: DriverSpec::Network {
                        model: mlp.clone(),
                        pid: *pid,
                        ood: Default::default(),
                        hold: UpperHold::ChunkEnd,
                    },
                    seed: 0,
                    out_dir: out.join(if i == 0 { "mlp" } else { "mlp_pid" }),
                    log_timing: true,
                };
                let stop = &stop;
                s.spawn(move || fgil_sim::runs::run(&req, stop))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().map_err(|_| anyhow::anyhow!("a demo run panicked")))
            .collect::<Vec<_>>()
    });
    say!("\nMLP on the unseen board height h = 1 cm, \"ABCD\" (upper layer: the teaching above)\n");
    say!("| run | IoU | Chamfer [mm] | x RMSE [mm] | ink coverage | tick p99 [µs] | overlay |");
    say!("|---|---:|---:|---:|---:|---:|---|");
    for ((label, _), o) in runs.iter().zip(outputs) {
        let o = o??;
        let s = &o.summary;
        let opt = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.2}"));
        say!(
            "| MLP {label} | {:.3} | {} | {} | {:.2} | {:.1} | {} |",
            s.drawing.iou,
            opt(s.drawing.chamfer_mm),
            opt(s.x_rmse_mm),
            s.drawing.ink_coverage,
            s.timing.p99_us,
            o.png.display()
        );
        if let Some(f) = &s.fault {
            say!("  fault: {f}");
        }
    }
    say!(
        "\n{:.1} s; logs and summary.json files under {}",
        t0.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

/// The PID around the network (paper defaults Kp 2.0, Ki 0, Kd 0.2).
#[derive(clap::Args)]
struct PidArgs {
    /// Proportional gain.
    #[arg(long, default_value_t = NnPidGains::PAPER.kp, conflicts_with = "no_pid")]
    kp: f64,
    /// Integral gain.
    #[arg(long, default_value_t = NnPidGains::PAPER.ki, conflicts_with = "no_pid")]
    ki: f64,
    /// Derivative gain.
    #[arg(long, default_value_t = NnPidGains::PAPER.kd, conflicts_with = "no_pid")]
    kd: f64,
    /// Run the network without the PID.
    #[arg(long)]
    no_pid: bool,
}

impl PidArgs {
    fn gains(&self) -> Option<NnPidGains> {
        (!self.no_pid).then_some(NnPidGains {
            kp: self.kp,
            ki: self.ki,
            kd: self.kd,
        })
    }
}

fn print_run(o: &fgil_sim::runs::RunOutput) {
    let s = &o.summary;
    let opt = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.2}"));
    say!(
        "{}: IoU {:.3}, Chamfer {} mm, x RMSE {} mm, coverage {:.2}, {:.1} s simulated at {:.0}× real time, tick p99 {:.1} µs{}{}",
        o.driver,
        s.drawing.iou,
        opt(s.drawing.chamfer_mm),
        opt(s.x_rmse_mm),
        s.drawing.ink_coverage,
        s.secs,
        s.real_time_factor,
        s.timing.p99_us,
        s.fault.as_deref().map(|f| format!(" — FAULT: {f}")).unwrap_or_default(),
        if s.interrupted { " — interrupted, log closed" } else { "" },
    );
    if let Some(ood) = s.ood.as_ref().filter(|o| o.nn_steps_flagged > 0) {
        let worst = &ood.channels[0];
        say!(
            "out of distribution: {} of {} NN steps had an input beyond {} σ of training (worst: {} at {:.1} σ)",
            ood.nn_steps_flagged, ood.nn_steps, ood.threshold_sigma, worst.name, worst.max_sigma
        );
    }
    say!(
        "{} {} {}",
        o.mcap.display(),
        o.png.display(),
        o.mcap.with_file_name("summary.json").display()
    );
}

/// The last termination signal received (0: none), so that the process can exit 128 + it, as
/// shells report a process ended by a signal: a script tells an interrupted run from a
/// finished one (issue 13).
static RECEIVED: std::sync::OnceLock<Arc<AtomicUsize>> = std::sync::OnceLock::new();

/// SIGINT, SIGTERM and SIGHUP set the returned flag: the run stops at the next tick, closes
/// its log and writes its summary (`interrupted: true`).
fn stop_flag() -> Result<Arc<AtomicBool>> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let stop = Arc::new(AtomicBool::new(false));
    let received = RECEIVED.get_or_init(|| Arc::new(AtomicUsize::new(0)));
    for sig in [SIGINT, SIGTERM, SIGHUP] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .context("installing the signal handler")?;
        signal_hook::flag::register_usize(sig, Arc::clone(received), sig as usize)
            .context("installing the signal handler")?;
    }
    Ok(stop)
}

fn received_signal() -> Option<usize> {
    RECEIVED
        .get()
        .map(|r| r.load(Ordering::Relaxed))
        .filter(|&s| s != 0)
}

fn main() -> Result<std::process::ExitCode> {
    let result = run_command(Cli::parse().command);
    match (received_signal(), result) {
        (None, r) => r.map(|()| std::process::ExitCode::SUCCESS),
        (Some(sig), r) => {
            if let Err(e) = r {
                // What failed after the interrupt is a consequence of it (e.g. a study with
                // runs cut short), not a separate error.
                eprintln!("interrupted (signal {sig}): {e}");
            } else {
                eprintln!("interrupted (signal {sig}): the outputs are closed and readable");
            }
            Ok(std::process::ExitCode::from(128 + sig as u8))
        }
    }
}

fn run_command(command: Command) -> Result<()> {
    match command {
        Command::Teach {
            text,
            shape,
            char_height,
            height,
            seed,
            no_timing,
            out,
        } => {
            let drawing = match (text, shape) {
                (Some(text), None) => Drawing::Text {
                    text,
                    char_height_m: parse_length(&char_height)?,
                },
                (None, Some(s)) => Drawing::Shape(s),
                _ => bail!("give exactly one of --text or --shape"),
            };
            let job = TrialJob {
                mode: Mode::DirectTeaching,
                drawing,
                height_m: parse_length(&height)?,
                seed,
                out: out.clone(),
                log_timing: !no_timing,
            };
            let stop = stop_flag()?;
            let t0 = std::time::Instant::now();
            let s = run_job(&job, &stop)?;
            let png = out.with_extension("png");
            render(&out, None, &png)?;
            say!(
                "{}: {:.1} s simulated in {:.2} s ({:.0}× real time), {} ink ticks, peak nib force {:.2} N{}",
                out.display(), s.secs, t0.elapsed().as_secs_f64(), s.secs / t0.elapsed().as_secs_f64(), s.ink_ticks, s.peak_normal_n,
                if s.interrupted { " — interrupted, log closed" } else { "" }
            );
            say!("{}: the ink", png.display());
        }
        Command::Collect { out, seed, jobs } => collect(out, seed, jobs)?,
        Command::Run {
            model,
            upper,
            height,
            pid,
            sliding,
            ood_sigma,
            ood_fault,
            seed,
            no_timing,
            out,
        } => {
            let ood = fgil_core::runtime::OodParams {
                threshold_sigma: ood_sigma,
                fault: ood_fault,
            };
            let req = RunRequest {
                upper,
                height_m: parse_length(&height)?,
                driver: DriverSpec::Network {
                    model,
                    pid: pid.gains(),
                    ood,
                    hold: if sliding {
                        UpperHold::Sliding
                    } else {
                        UpperHold::ChunkEnd
                    },
                },
                seed,
                out_dir: out,
                log_timing: !no_timing,
            };
            let stop = stop_flag()?;
            print_run(&fgil_sim::runs::run(&req, &stop)?);
        }
        Command::Experiment {
            which,
            out,
            mlp,
            lstm,
            runs,
            jobs,
        } => {
            use fgil_sim::experiment::{run_study, StudyConfig, Which};
            let which = match which {
                WhichArg::Gains => vec![Which::Gains],
                WhichArg::Compare => vec![Which::Compare],
                WhichArg::Generalize => vec![Which::Generalize],
                WhichArg::All => vec![Which::Gains, Which::Compare, Which::Generalize],
            };
            let cfg = StudyConfig {
                out: out.clone(),
                mlp,
                lstm,
                runs,
                threads: threads(jobs),
            };
            let t0 = std::time::Instant::now();
            let stop = stop_flag()?;
            let rows = run_study(&cfg, &which, &stop)?;
            say!(
                "{} runs in {:.0} s → {}",
                rows.len(),
                t0.elapsed().as_secs_f64(),
                out.join("results.md").display()
            );
        }
        Command::Demo { out, mlp } => demo(out, mlp)?,
        Command::Playback {
            upper,
            height,
            seed,
            no_timing,
            out,
        } => {
            let req = RunRequest {
                upper,
                height_m: parse_length(&height)?,
                driver: DriverSpec::Playback,
                seed,
                out_dir: out,
                log_timing: !no_timing,
            };
            let stop = stop_flag()?;
            print_run(&fgil_sim::runs::run(&req, &stop)?);
        }
        Command::Render {
            log,
            reference,
            out,
            allow_truncated,
        } => {
            let options = fgil_sim::read::ReadOptions { allow_truncated };
            fgil_sim::session::render_with(&log, reference.as_deref(), &out, options)?;
            say!("{}", out.display());
        }
    }
    Ok(())
}

fn collect(out: PathBuf, seed: u64, jobs: Option<usize>) -> Result<()> {
    let threads = jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let stop = stop_flag()?;
    let t0 = std::time::Instant::now();
    let manifest = fgil_sim::session::collect(&out, seed, threads, &stop, &|n, total, e| {
        eprintln!(
            "[{n:>2}/{total}] {} ({:.1} s, {} ink ticks)",
            e.file, e.summary.secs, e.summary.ink_ticks
        );
    })?;
    let total = fgil_sim::session::dataset_jobs(&out, seed).len();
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
