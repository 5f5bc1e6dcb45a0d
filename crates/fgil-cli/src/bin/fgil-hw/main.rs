//! `fgil-hw`: the real CRANE-X7 on its Dynamixel bus — check the servos, write autonomously
//! with the shipped network, and an emulated bus of the arm's servos for trying all of it
//! without hardware. Every error is handled once, here.

/// `println!` that ignores a closed stdout.
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write;
        let _ = writeln!(std::io::stdout().lock(), $($t)*);
    }};
}

mod commands;

use clap::Parser;
use fgil_cli::hw_args as args;
use fgil_cli::signals;

fn main() -> anyhow::Result<std::process::ExitCode> {
    // before anything else: no signal may meet a default handler during set-up
    signals::install(signals::Second::Waits)?;
    let result = commands::run_command(args::Cli::parse());
    match (signals::received_signal(), result) {
        (None, r) => r,
        (Some(sig), r) => {
            if let Err(e) = r {
                eprintln!("after the interrupt: {e:#}");
            }
            Ok(std::process::ExitCode::from((128 + sig).min(255) as u8))
        }
    }
}
