//! The command line: every subcommand and its options.

use crate::gains::GainArgs;
use crate::run_settings::{EndArgs, PidFeedbackArg, RunSettingsArgs};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// `fgil-sim`.
#[derive(Parser)]
#[command(
    name = "fgil-sim",
    version,
    about = "An arm (the CRANE-X7 by default, or any robot profile) in rapier writing on a whiteboard, logged to MCAP"
)]
pub struct Cli {
    /// The arm: a robot profile's name (`assets/robots/NAME`, built in: crane_x7, open_manipulator_x) or a folder
    /// holding a profile.toml and its URDF.
    #[arg(long, global = true, default_value = fgil_core::robot::DEFAULT_ROBOT)]
    pub robot: String,
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// What to do.
#[derive(Subcommand)]
pub enum Command {
    /// Record the paper's dataset: 5 lines and 2 circles at h = 0 and 2 cm, 5 bilateral
    /// teleoperation trials each (70 MCAP files) and manifest.json with the 56/14 split.
    Collect(CollectArgs),
    /// Record one direct-teaching trial (the upper layer's trajectory) to FILE.mcap and its
    /// ink to FILE.png.
    Teach(TeachArgs),
    /// One autonomous run: the upper layer from a direct-teaching record, the network every
    /// 20 ms with the PID around it, the hybrid controller every 2 ms. Writes DIR/run.mcap,
    /// DIR/overlay.png and DIR/summary.json.
    Run(RunArgs),
    /// The "playback of direct teaching" baseline: the record's angles as position commands,
    /// no force control. Same outputs as `run`.
    Playback(PlaybackArgs),
    /// The paper's experiments: PID gain sweeps, the comparison of methods, generalization to
    /// unseen characters and heights. Writes every run, results.md/.json and the figures.
    Experiment(ExperimentArgs),
    /// The main job for a newcomer: teach "ABCD", write it with the shipped MLP at the unseen
    /// h = 1 cm without and with PID, print the IoU/Chamfer table; overlays and logs in DIR.
    Demo(DemoArgs),
    /// Draw the ink of a log as a PNG, optionally black over a reference log's ink in cyan.
    Render(RenderArgs),
    /// Plan TEXT without a teaching: the font's strokes as a nib path (hover, press, write,
    /// lift), timed under speed and acceleration limits, turned into joint angles by QP
    /// inverse kinematics; written as an upper-layer record (FILE.mcap) that `run` and
    /// `playback` take like a teaching. Text the arm cannot write is refused, with where.
    Plan(PlanArgs),
    /// Plan TEXT and write it autonomously with the network (the shipped MLP by default) and
    /// the PID: DIR/plan.mcap, then `run`'s DIR/run.mcap, overlay.png and summary.json.
    Write(WriteArgs),
    /// The stability map of the learned loop: run the upper layer once, linearize the closed
    /// loop (the MLP's Jacobian, the PID, the observers, the hybrid controller, the arm) at
    /// every NN step of the run, and report the spectral radius over a grid of PID gains; then
    /// sweep the paper's gain lines in simulation past its range and compare the predicted and
    /// the measured onset of oscillation. Writes DIR/stability.json, stability_map.png,
    /// stability_lines.png, the run (DIR/nominal) and the sweep's runs (DIR/sweep).
    Analyze(AnalyzeArgs),
}

/// Which experiment.
#[derive(Clone, Copy, clap::ValueEnum)]
#[allow(missing_docs)]
pub enum WhichArg {
    Gains,
    Compare,
    Generalize,
    All,
}

/// The options of `collect`.
#[derive(clap::Args)]
pub struct CollectArgs {
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Base seed of the human variation.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (default: the available cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Only these shapes, comma-separated (default: all seven), each trial the same as in
    /// the whole dataset (a smaller dataset for a test or a rehearsal on the bus).
    #[arg(long, value_delimiter = ',')]
    pub shapes: Option<Vec<String>>,
    /// Trials per shape and height, 2–5 (the last is the validation trial).
    #[arg(long, default_value_t = fgil_study::session::DATASET_TRIALS)]
    pub trials: u32,
}

/// The options of `teach`.
#[derive(clap::Args)]
pub struct TeachArgs {
    /// Text to write in the stroke font (A–Z, 0–9, space).
    #[arg(long, conflicts_with = "shape", required_unless_present = "shape")]
    pub text: Option<String>,
    /// A shape: circle, circle-1, circle-2, line-1 … line-5.
    #[arg(long)]
    pub shape: Option<String>,
    /// Character height, with unit.
    #[arg(long, default_value = fgil_font::DEFAULT_CHAR_HEIGHT)]
    pub char_height: String,
    /// The board, the seed and the log.
    #[command(flatten)]
    pub board: BoardArgs,
    /// Output MCAP file.
    #[arg(long)]
    pub out: PathBuf,
}

/// The options of `run`.
#[derive(clap::Args)]
pub struct RunArgs {
    /// Weight file (default: the shipped MLP).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// The record, the board and the output.
    #[command(flatten)]
    pub common: AutonomousArgs,
    /// The run's settings (the same options as `fgil-hw run`).
    #[command(flatten)]
    pub settings: RunSettingsArgs,
}

/// The options of `playback`.
#[derive(clap::Args)]
pub struct PlaybackArgs {
    /// The record, the board and the output.
    #[command(flatten)]
    pub common: AutonomousArgs,
    /// Brake and settle (the same options as `fgil-hw playback`).
    #[command(flatten)]
    pub end: EndArgs,
}

/// What every autonomous run (`run`, `playback`) takes.
#[derive(clap::Args)]
pub struct AutonomousArgs {
    /// Upper-layer record (a teaching or a plan).
    #[arg(long)]
    pub upper: PathBuf,
    /// The board, the seed and the log.
    #[command(flatten)]
    pub board: BoardArgs,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
}

/// What to write and how large.
#[derive(clap::Args)]
pub struct TextArgs {
    /// Text to write in the stroke font (A–Z, 0–9, space).
    #[arg(long)]
    pub text: String,
    /// Character height, with unit.
    #[arg(long, default_value = fgil_font::DEFAULT_CHAR_HEIGHT)]
    pub char_height: String,
    /// Board height h with unit (`1cm`, `10mm`, `0.01m`).
    #[arg(long)]
    pub height: String,
    /// Writing speed [m/s] (default: the demonstrations').
    #[arg(long)]
    pub speed: Option<f64>,
    /// Track the pen axis only and leave the hand's spin about it to the posture term (the
    /// wrist keeps its start angle); by default the spin is held in the world, as in every
    /// demonstration.
    #[arg(long)]
    pub free_spin: bool,
}

/// The options of `plan`.
#[derive(clap::Args)]
pub struct PlanArgs {
    /// What to write.
    #[command(flatten)]
    pub text: TextArgs,
    /// Output MCAP file.
    #[arg(long)]
    pub out: PathBuf,
}

/// The options of `write`.
#[derive(clap::Args)]
pub struct WriteArgs {
    /// What to write.
    #[command(flatten)]
    pub text: TextArgs,
    /// Weight file (default: the shipped MLP).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// The run's settings (the same options as `run`).
    #[command(flatten)]
    pub settings: RunSettingsArgs,
    /// Seed of the run-to-run variation.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Leave the wall-clock timing topic out (byte-reproducible log).
    #[arg(long)]
    pub no_timing: bool,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
}

/// The board, the seed and the log of one simulated session (`teach`, `run`, `playback`).
#[derive(clap::Args)]
pub struct BoardArgs {
    /// Board height h with unit (`1cm`, `10mm`, `0.01m`).
    #[arg(long)]
    pub height: String,
    /// Seed of the variation (the operator's in `teach`, run-to-run in `run`/`playback`).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Leave the wall-clock timing topic out, so the same seed gives a byte-identical log.
    #[arg(long)]
    pub no_timing: bool,
}

/// The options of `experiment`.
#[derive(clap::Args)]
pub struct ExperimentArgs {
    /// gains, compare, generalize or all.
    #[arg(value_enum)]
    pub which: WhichArg,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// MLP weight file (default: the shipped MLP, see `FGIL_MODELS_DIR`).
    #[arg(long)]
    pub mlp: Option<PathBuf>,
    /// LSTM weight file (default: the shipped LSTM).
    #[arg(long)]
    pub lstm: Option<PathBuf>,
    /// Runs (seeds) per cell of compare and generalize.
    #[arg(long, default_value_t = 5)]
    pub runs: u64,
    /// Worker threads (default: the available cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// The networks' weights: f32 (the paper's) or f16, a named option for simulated
    /// rollouts only (half the memory traffic; its effect on the tables: docs/benchmarks.md).
    #[arg(long, value_enum, default_value_t = WeightsArg::F32)]
    pub weights: WeightsArg,
    /// The networks' run settings: fgil (the default: the PID on the measured state, Kp 3.0,
    /// Kd 0.3) or paper (the paper as read: on the prediction, Kp 2.0, Kd 0.2); the gain sweeps
    /// take the preset's PID form.
    #[arg(long, value_enum, default_value_t = crate::run_settings::PresetArg::Fgil)]
    pub preset: crate::run_settings::PresetArg,
}

/// How the network's weights are stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum WeightsArg {
    /// 32-bit floats (the paper's; the default).
    F32,
    /// 16-bit floats, f32 arithmetic.
    F16,
}

impl WeightsArg {
    /// The runtime's weight storage.
    pub fn precision(self) -> fgil_core::nn::WeightPrecision {
        match self {
            Self::F32 => fgil_core::nn::WeightPrecision::F32,
            Self::F16 => fgil_core::nn::WeightPrecision::F16,
        }
    }
}

/// The options of `demo`.
#[derive(clap::Args)]
pub struct DemoArgs {
    /// Output directory.
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    /// MLP weight file (default: the shipped MLP, see `FGIL_MODELS_DIR`).
    #[arg(long)]
    pub mlp: Option<PathBuf>,
}

/// The options of `render`.
#[derive(clap::Args)]
pub struct RenderArgs {
    /// The log.
    pub log: PathBuf,
    /// A reference log drawn underneath in cyan.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Output PNG.
    #[arg(long)]
    pub out: PathBuf,
    /// Read a log without its summary (a killed run) up to its last complete chunk.
    #[arg(long)]
    pub allow_truncated: bool,
}

/// The options of `analyze`.
#[derive(clap::Args)]
pub struct AnalyzeArgs {
    /// Weight file, an MLP (default: the shipped MLP).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Upper-layer record (a teaching or a plan).
    #[arg(long)]
    pub upper: PathBuf,
    /// Board height h with unit (`1cm`, `10mm`, `0.01m`); default: the record's.
    #[arg(long)]
    pub height: Option<String>,
    /// Seed of the run-to-run variation.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The run linearized around: the preset's PID form and gains (fgil, the default, or
    /// paper), each option given replacing the preset's.
    #[arg(long, value_enum, default_value_t = crate::run_settings::PresetArg::Fgil)]
    pub preset: crate::run_settings::PresetArg,
    /// The gains of the run linearized around.
    #[command(flatten)]
    pub gains: GainArgs,
    /// The map's Kp values: `start:stop:step` or a list `a,b,c`.
    #[arg(long, default_value = "0:4.8:0.4")]
    pub map_kp: String,
    /// The map's Kd values.
    #[arg(long, default_value = "0:1.2:0.1")]
    pub map_kd: String,
    /// The map's Ki values (one map each).
    #[arg(long, default_value = "0")]
    pub map_ki: String,
    /// Linearize every N-th NN step of the run.
    #[arg(long, default_value_t = 2)]
    pub every: usize,
    /// What the PID compares the target with (default: the preset's; the paper: the
    /// prediction).
    #[arg(long, value_enum)]
    pub pid_feedback: Option<PidFeedbackArg>,
    /// Predict the gain lines without simulating them.
    #[arg(long)]
    pub no_sweep: bool,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
}
