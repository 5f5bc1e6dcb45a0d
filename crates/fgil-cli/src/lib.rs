//! The command lines of `fgil-sim` and `fgil-hw`, as a library so that both binaries share
//! one declaration of a run's settings, a test can compare what each command takes, and
//! Python's `fgil` console script runs `fgil-sim` itself ([`sim::main_with`]).

/// `println!` that ignores a closed stdout (e.g. piped into `head`) instead of panicking.
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write;
        let _ = writeln!(std::io::stdout().lock(), $($t)*);
    }};
}

pub mod args;
pub mod gains;
#[path = "bin/fgil-hw/args.rs"]
pub mod hw_args;
pub mod models;
pub mod run_settings;
pub mod signals;
pub mod sim;

#[cfg(test)]
mod same_options;
