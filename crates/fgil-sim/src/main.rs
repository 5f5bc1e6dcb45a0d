//! `fgil-sim`: the simulated CRANE-X7 writing on a whiteboard.

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use fgil_sim::scene::Mode;
use fgil_sim::session::{render, run_job, Drawing, TrialJob};
use fgil_sim::units::parse_length;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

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
    },
}

fn stop_flag() -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .context("installing the signal handler")?;
    }
    Ok(stop)
}

fn main() -> Result<()> {
    match Cli::parse().command {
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
            println!(
                "{}: {:.1} s simulated in {:.2} s ({:.0}× real time), {} ink ticks, peak nib force {:.2} N{}",
                out.display(), s.secs, t0.elapsed().as_secs_f64(), s.secs / t0.elapsed().as_secs_f64(), s.ink_ticks, s.peak_normal_n,
                if s.interrupted { " — interrupted, log closed" } else { "" }
            );
            println!("{}: the ink", png.display());
        }
        Command::Collect { out, seed, jobs } => collect(out, seed, jobs)?,
        Command::Render {
            log,
            reference,
            out,
        } => {
            render(&log, reference.as_deref(), &out)?;
            println!("{}", out.display());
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
    println!(
        "{} trials in {:.1} s → {}",
        manifest.len(),
        t0.elapsed().as_secs_f64(),
        out.join("manifest.json").display()
    );
    Ok(())
}
