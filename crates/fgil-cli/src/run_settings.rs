//! The options of a run's [`RunSettings`], one declaration for `fgil-sim run`/`write`/
//! `playback` and `fgil-hw run`/`playback`: the same names, help and defaults on both plants
//! (a test compares them), the defaults read from [`RunSettings::paper`].

use crate::gains::GainArgs;
use fgil_core::runtime::{OodParams, PidFeedback, UpperHold};
use fgil_core::session::RunSettings;

/// What the PID compares the upper layer's target with.
#[derive(Clone, Copy, Default, clap::ValueEnum)]
pub enum PidFeedbackArg {
    /// The network's own prediction (the paper's eq. 1).
    #[default]
    Prediction,
    /// The measured angles and velocities (an ordinary outer loop; not the paper's).
    Measured,
}

impl PidFeedbackArg {
    /// The runtime's setting.
    pub fn feedback(self) -> PidFeedback {
        match self {
            PidFeedbackArg::Prediction => PidFeedback::Prediction,
            PidFeedbackArg::Measured => PidFeedback::Measured,
        }
    }
}

/// The PID around the network (paper defaults Kp 2.0, Ki 0, Kd 0.2).
#[derive(clap::Args)]
pub struct PidArgs {
    /// The gains.
    #[command(flatten)]
    pub gains: GainArgs,
    /// Run the network without the PID.
    #[arg(long, conflicts_with_all = ["kp", "ki", "kd"])]
    pub no_pid: bool,
    /// What the PID compares the target with: the network's prediction (the paper) or the
    /// measured state (docs/stability.md: the paper's form flips from Kp ≈ 2 with this MLP).
    #[arg(long, value_enum, default_value_t = PidFeedbackArg::Prediction, conflicts_with = "no_pid")]
    pub pid_feedback: PidFeedbackArg,
}

impl PidArgs {
    /// The gains, or none with `--no-pid` (not yet validated).
    pub fn gains(&self) -> Option<fgil_core::blocks::pid::NnPidGains> {
        (!self.no_pid).then_some(self.gains.gains())
    }
}

/// How a run ends: the brake after a fault and the settle after the record.
#[derive(clap::Args)]
pub struct EndArgs {
    /// After a fault the arm brakes this long before the run ends [s].
    #[arg(long, default_value_t = RunSettings::BRAKE_SECS)]
    pub brake_secs: f64,
    /// The run goes on this long after the upper layer's last point [s].
    #[arg(long, default_value_t = RunSettings::SETTLE_SECS)]
    pub settle_secs: f64,
}

impl EndArgs {
    /// The settings of a playback: the paper's, with this brake and settle, validated.
    pub fn settings(&self) -> fgil_core::Result<RunSettings> {
        let s = RunSettings {
            brake_secs: self.brake_secs,
            settle_secs: self.settle_secs,
            ..RunSettings::paper()
        };
        s.validate()?;
        Ok(s)
    }
}

/// Every setting of a network run.
#[derive(clap::Args)]
pub struct RunSettingsArgs {
    /// The PID.
    #[command(flatten)]
    pub pid: PidArgs,
    /// Slide the upper-layer input (always 10 steps ahead) instead of holding the chunk end.
    #[arg(long)]
    pub sliding: bool,
    /// A network input beyond this many training σ is out of distribution (logged on
    /// /runtime/event and counted in summary.json).
    #[arg(long, default_value_t = OodParams::DEFAULT_SIGMA)]
    pub ood_sigma: f64,
    /// Brake to a stop on the first out-of-distribution input instead of warning.
    #[arg(long)]
    pub ood_fault: bool,
    /// Brake and settle.
    #[command(flatten)]
    pub end: EndArgs,
}

impl RunSettingsArgs {
    /// The run's settings, validated (a bad value is refused naming it, before any work).
    pub fn settings(&self) -> fgil_core::Result<RunSettings> {
        let s = RunSettings {
            pid: self.pid.gains(),
            pid_feedback: self.pid.pid_feedback.feedback(),
            hold: match self.sliding {
                true => UpperHold::Sliding,
                false => UpperHold::ChunkEnd,
            },
            ood: OodParams {
                threshold_sigma: self.ood_sigma,
                fault: self.ood_fault,
            },
            brake_secs: self.end.brake_secs,
            settle_secs: self.end.settle_secs,
        };
        s.validate()?;
        Ok(s)
    }
}
