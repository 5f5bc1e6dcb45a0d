//! The PID's three gains as command-line options, one declaration for every command that
//! takes them (`fgil-sim run`/`write`/`demo`'s PID, `analyze`'s run, `fgil-hw run`).

use fgil_core::blocks::pid::NnPidGains;

/// `--kp`, `--ki`, `--kd`, the paper's values by default (Kp 2.0, Ki 0, Kd 0.2).
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct GainArgs {
    /// Proportional gain [rad/rad].
    #[arg(long, default_value_t = fgil_core::robot::crane_x7::PAPER_PID_GAINS.kp_rad_per_rad)]
    pub kp: f64,
    /// Integral gain [1/s].
    #[arg(long, default_value_t = fgil_core::robot::crane_x7::PAPER_PID_GAINS.ki_per_s)]
    pub ki: f64,
    /// Derivative gain [s].
    #[arg(long, default_value_t = fgil_core::robot::crane_x7::PAPER_PID_GAINS.kd_secs)]
    pub kd: f64,
}

impl GainArgs {
    /// The gains (not yet validated).
    pub fn gains(&self) -> NnPidGains {
        NnPidGains::new(self.kp, self.ki, self.kd)
    }
}
