//! The PID's three gains as command-line options, one declaration for every command that
//! takes them (`fgil-sim run`/`write`/`demo`'s PID, `analyze`'s run, `fgil-hw run`).

use fgil_core::blocks::pid::NnPidGains;

/// `--kp`, `--ki`, `--kd`, the paper's values by default (Kp 2.0, Ki 0, Kd 0.2).
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct GainArgs {
    /// Proportional gain [rad/rad].
    #[arg(long, default_value_t = NnPidGains::PAPER.kp_rad_per_rad)]
    pub kp: f64,
    /// Integral gain [1/s].
    #[arg(long, default_value_t = NnPidGains::PAPER.ki_per_s)]
    pub ki: f64,
    /// Derivative gain [s].
    #[arg(long, default_value_t = NnPidGains::PAPER.kd_secs)]
    pub kd: f64,
}

impl GainArgs {
    /// The gains (not yet validated).
    pub fn gains(&self) -> NnPidGains {
        NnPidGains::new(self.kp, self.ki, self.kd)
    }
}
