//! `fgil-sim`: the simulated arm writing on a whiteboard, as a function of its arguments, so
//! that the `fgil-sim` binary and Python's `fgil` console script run one command line. A thin
//! layer: it parses the arguments ([`crate::args`]), finds the shipped models
//! ([`crate::models`]), runs the libraries ([`commands`], [`demo`]) and prints ([`print`]);
//! every error is handled once, in [`main_with`].

mod analyze;
mod commands;
mod demo;
mod print;
mod write;

use crate::signals;
use clap::Parser;
use std::ffi::OsString;

/// Runs `fgil-sim` on `args` (the first is the program's name) and returns its exit status:
/// 0, 1 for an error (printed as `Error: …`, as a Rust `main` returning one does), 2 for a
/// command line clap refuses, 128 + the signal that interrupted it. Installs the signal
/// handlers first: no signal may meet a default handler during set-up.
pub fn main_with(args: impl IntoIterator<Item = impl Into<OsString> + Clone>) -> u8 {
    if let Err(e) = signals::install(signals::Second::ExitsAtOnce) {
        eprintln!("Error: {e:?}");
        return 1;
    }
    let cli = match crate::args::Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print(); // --help and --version are "errors" that print to stdout
            return e.exit_code().clamp(0, 255) as u8;
        }
    };
    let result = commands::run_command(cli);
    match (signals::received_signal(), result) {
        (None, Ok(())) => 0,
        (None, Err(e)) => {
            eprintln!("Error: {e:?}");
            1
        }
        (Some(sig), r) => {
            if let Err(e) = r {
                // What failed after the interrupt is a consequence of it (e.g. a study with
                // runs cut short), not a separate error.
                eprintln!("interrupted (signal {sig}): {e}");
            } else {
                eprintln!("interrupted (signal {sig}): the outputs are closed and readable");
            }
            128 + sig as u8
        }
    }
}
