//! `fgil-sim`: the simulated arm writing on a whiteboard; the command is
//! [`fgil_cli::sim::main_with`], which Python's `fgil` console script runs too.

fn main() -> std::process::ExitCode {
    std::process::ExitCode::from(fgil_cli::sim::main_with(std::env::args_os()))
}
