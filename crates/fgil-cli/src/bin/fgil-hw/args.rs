//! The command line of `fgil-hw`.

use crate::run_settings::{EndArgs, RunSettingsArgs};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// The real CRANE-X7 on its Dynamixel Protocol 2.0 bus.
#[derive(Parser)]
#[command(version, about)]
pub struct Cli {
    /// The arm: a robot profile's name (`assets/robots/NAME`, built in: crane_x7, open_manipulator_x) or a folder
    /// holding a profile.toml, its URDF and its servo map.
    #[arg(long, global = true, default_value = fgil_core::robot::DEFAULT_ROBOT)]
    pub robot: String,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand)]
pub enum Command {
    /// List the arm's servos (ID, model, firmware, temperature, voltage, shutdown); exits
    /// non-zero if one is missing, not the model expected, or shut down.
    Check(CheckArgs),
    /// One autonomous run on the real arm: the servos' own position control moves the arm to
    /// the record's first angles (from above, over seconds), then the network every 20 ms
    /// with the PID, the hybrid controller every 2 ms at 500 Hz. Writes DIR/run.mcap and
    /// prints the loop's timing. Every stop (the end, a fault, Ctrl-C) brakes, then does
    /// what --on-stop says, and closes the log.
    Run(RunArgs),
    /// Direct teaching on the real arm: force-free control (gravity and friction compensated;
    /// the twist joint and the gripper held) while you guide the pen, for SECS seconds or
    /// until Ctrl-C. Writes FILE.mcap, an upper-layer record `run` and `fgil-sim run` take
    /// (the nib's pose by forward kinematics; no ink or force: a real arm has no such sensor).
    Teach(TeachArgs),
    /// Playback of a record on the real arm (its angles as position commands, no force
    /// control). Writes DIR/run.mcap.
    Playback(PlaybackArgs),
    /// Bilateral teleoperation with two arms, each on its own bus: the 4-channel law between
    /// them, for SECS seconds or until Ctrl-C. Writes FILE.mcap with both arms' topics.
    Collect(CollectArgs),
    /// Calibrate the arm: from its rest pose, an excitation of its six nib axes (about 24 s,
    /// the nib kept 3 cm above the board) in current control, then a least-squares fit of
    /// each joint's torque constant, Coulomb and viscous friction; writes FILE (JSON) for
    /// `--calibration`. Weigh the pen first (`--pen-mass`): its mass is not separable from
    /// J2's torque constant by this excitation.
    Identify(IdentifyArgs),
    /// Move the arm to its rest pose under the servos' own position control and leave it
    /// held there, torque on (it keeps holding after this program exits).
    Park(BusArgs),
    /// Turn the torque off: the arm falls unless something holds it. Only this command and
    /// `--on-stop limp` do.
    Limp(BusArgs),
    /// Reboot servos that shut down (overload, overheating, …: `check` names them), or those
    /// given with --id: each restarts with its torque off and its errors cleared. Exits
    /// non-zero if one does not come back clear.
    Reboot(RebootArgs),
    /// An emulated bus of the arm's servos on a pseudo-terminal, backed by the simulator at
    /// the start pose of a record: LINK becomes a serial device the driver (or ROBOTIS's SDK)
    /// opens like the arm's. Runs until Ctrl-C.
    Emulate(EmulateArgs),
    /// Print the instruction packet the driver sends for one operation, in hex (to compare
    /// with another implementation's bytes).
    Encode(EncodeArgs),
}

/// The bus.
#[derive(clap::Args, Clone)]
pub struct BusArgs {
    /// Serial device of the bus (e.g. /dev/ttyUSB0).
    #[arg(long)]
    pub port: PathBuf,
    /// Baud rate [bit/s] (the CRANE-X7's default: 3 Mbps).
    #[arg(long, default_value_t = 3_000_000)]
    pub baud: u32,
    /// How long to wait for a servo's answer [ms].
    #[arg(long, default_value_t = 5.0)]
    pub timeout_ms: f64,
}

/// The bus, and the arm driven on it.
#[derive(clap::Args)]
pub struct PortArgs {
    /// The bus.
    #[command(flatten)]
    pub bus: BusArgs,
    /// Torque ramp at start [s]: the controller's torque comes in over this long, from the
    /// gravity-holding torque.
    #[arg(long, default_value_t = 0.5)]
    pub ramp_secs: f64,
    /// A gap between two torque writes longer than this stops the run [ms] (the watchdog; on
    /// a machine that is not real time, e.g. an emulated arm on a busy test machine, raise it).
    /// The servos' own Bus Watchdog (100 ms) is set beyond it: the host's guard fires first.
    #[arg(long, default_value_t = 50.0)]
    pub max_gap_ms: f64,
    /// Run the control loop's thread in Linux's SCHED_FIFO at this priority (1–99), the
    /// process's memory locked; refused before anything else without the privileges
    /// (CAP_SYS_NICE and CAP_IPC_LOCK, or `ulimit -r` / `ulimit -l`). Default: the ordinary
    /// scheduler.
    #[arg(long)]
    pub rt_priority: Option<u8>,
    /// What every stop ends with, once the arm has braked — the end, a fault, Ctrl-C, an
    /// error: `hold` lifts the pen 3 cm along its axis and leaves the arm to the servos' own
    /// position control, torque on (it keeps holding if this program dies); `park` moves it
    /// to the rest pose and holds it there; `limp` turns the torque off (the arm falls unless
    /// something holds it).
    #[arg(long, value_enum, default_value_t = OnStopArg::Hold)]
    pub on_stop: OnStopArg,
    /// A calibration written by `fgil-hw identify`: its torque constants turn every torque
    /// into current, its friction and pen are the observer's. Default: the nominal arm.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
}

/// The options of `identify`.
#[derive(clap::Args)]
pub struct IdentifyArgs {
    /// The bus and the arm on it.
    #[command(flatten)]
    pub port: PortArgs,
    /// The pen's mass as weighed, gripped as in every run [kg] (default: the URDF's).
    #[arg(long)]
    pub pen_mass: Option<f64>,
    /// Output calibration file (JSON).
    #[arg(long)]
    pub out: PathBuf,
}

/// `--on-stop`'s values: [`fgil_hw::plant::OnStop`].
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum OnStopArg {
    /// Pen lifted, arm held by the servos.
    Hold,
    /// Moved to the rest pose and held.
    Park,
    /// Torque off.
    Limp,
}

impl From<OnStopArg> for fgil_hw::plant::OnStop {
    fn from(a: OnStopArg) -> Self {
        match a {
            OnStopArg::Hold => Self::Hold,
            OnStopArg::Park => Self::Park,
            OnStopArg::Limp => Self::Limp,
        }
    }
}

/// The options of `run`.
#[derive(clap::Args)]
pub struct RunArgs {
    /// The bus and the arm on it.
    #[command(flatten)]
    pub port: PortArgs,
    /// Weight file (default: the shipped MLP).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Upper-layer record (a teaching or a plan).
    #[arg(long)]
    pub upper: PathBuf,
    /// The run's settings (the same options as `fgil-sim run`).
    #[command(flatten)]
    pub settings: RunSettingsArgs,
    /// How far from the record's start pose an axis may stand once moved there [rad] (at
    /// most half the supervisor's tracking bound).
    #[arg(long, default_value_t = fgil_hw::plant::MAX_START_TOLERANCE_RAD)]
    pub start_tolerance: f64,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
}

/// The options of `teach`.
#[derive(clap::Args)]
pub struct TeachArgs {
    /// The bus and the arm on it.
    #[command(flatten)]
    pub port: PortArgs,
    /// Board height h with unit (recorded for the runs that use the teaching).
    #[arg(long)]
    pub height: String,
    /// How long [s].
    #[arg(long, default_value_t = 30.0)]
    pub secs: f64,
    /// What you draw (recorded in the log).
    #[arg(long, default_value = "hardware")]
    pub drawing: String,
    /// Output MCAP file.
    #[arg(long)]
    pub out: PathBuf,
}

/// The options of `playback`.
#[derive(clap::Args)]
pub struct PlaybackArgs {
    /// The bus and the arm on it.
    #[command(flatten)]
    pub port: PortArgs,
    /// Upper-layer record (a teaching or a plan).
    #[arg(long)]
    pub upper: PathBuf,
    /// Brake and settle (the same options as `fgil-sim playback`).
    #[command(flatten)]
    pub end: EndArgs,
    /// How far from the record's start pose an axis may stand once moved there [rad] (at
    /// most half the supervisor's tracking bound).
    #[arg(long, default_value_t = fgil_hw::plant::MAX_START_TOLERANCE_RAD)]
    pub start_tolerance: f64,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
}

/// The options of `collect`.
#[derive(clap::Args)]
pub struct CollectArgs {
    /// The follower's bus (the arm that writes).
    /// The bus and the arm on it.
    #[command(flatten)]
    pub port: PortArgs,
    /// The leader's bus (the arm you move).
    #[arg(long)]
    pub leader_port: PathBuf,
    /// Board height h with unit.
    #[arg(long)]
    pub height: String,
    /// How long [s].
    #[arg(long, default_value_t = 30.0)]
    pub secs: f64,
    /// Output MCAP file.
    #[arg(long)]
    pub out: PathBuf,
}

/// The options of `check`.
#[derive(clap::Args)]
pub struct CheckArgs {
    /// The bus.
    #[command(flatten)]
    pub bus: BusArgs,
    /// A calibration to report (what `run --calibration` would load).
    #[arg(long)]
    pub calibration: Option<PathBuf>,
}

/// The options of `emulate`.
#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("drawing").args(["shape", "text"])))]
pub struct EmulateArgs {
    /// Where to put the serial device (a symbolic link to the pseudo-terminal).
    #[arg(long)]
    pub link: PathBuf,
    /// The record whose start pose the simulated arm stands in (an arm for `run`,
    /// `playback`, `teach`).
    #[arg(long, required_unless_present_any = ["shape", "text"], conflicts_with_all = ["shape", "text"])]
    pub upper: Option<PathBuf>,
    /// Instead of a record: an arm of the bilateral demonstration of this shape (circle,
    /// circle-1, circle-2, line-1 … line-5) as `fgil-sim collect` records it, at the start
    /// of the operator's plan (the follower; with `--operator` the leader).
    #[arg(long, conflicts_with = "text")]
    pub shape: Option<String>,
    /// The same for text in the stroke font (A–Z, 0–9, space).
    #[arg(long)]
    pub text: Option<String>,
    /// Character height of `--text`, with unit.
    #[arg(long, default_value = fgil_font::DEFAULT_CHAR_HEIGHT)]
    pub char_height: String,
    /// The demonstration's leader: the simulated operator's hand moves it along the plan
    /// from the first period the host drives current (no board: it writes in the air, the
    /// follower's contact comes back through the 4-channel law), and holds the plan's end.
    #[arg(long, requires = "drawing")]
    pub operator: bool,
    /// Board height with unit.
    #[arg(long, default_value = "0cm")]
    pub height: String,
    /// Seed of the variation: run to run with `--upper`, the operator's with `--shape` or
    /// `--text` (the seed of `fgil-sim collect`'s manifest).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write the emulated arm's ground truth to this MCAP log when the emulator stops: its
    /// true joint angles, velocities and torques every period and the ink its nib laid, as a
    /// simulated run logs them (`fgil-sim render`, `fgil.sim.compare_ink`, `fgil.load_trial`
    /// read it). Kept in memory until then: 64 kB per second emulated.
    #[arg(long)]
    pub truth: Option<PathBuf>,
}

/// The options of `reboot`.
#[derive(clap::Args)]
pub struct RebootArgs {
    /// The bus.
    #[command(flatten)]
    pub bus: BusArgs,
    /// Servo IDs to reboot (default: every servo of the arm that reports a shutdown).
    #[arg(long = "id")]
    pub ids: Vec<u8>,
}

/// The options of `encode`.
#[derive(clap::Args)]
pub struct EncodeArgs {
    /// ping ID | read ID ADDRESS LENGTH | write ID ADDRESS BYTE… | sync-read ADDRESS LENGTH
    /// ID… | sync-write ADDRESS LENGTH ID:HEX… | reboot ID
    #[arg(required = true, num_args = 1..)]
    pub op: Vec<String>,
}
