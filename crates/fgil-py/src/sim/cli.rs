//! `fgil-sim`'s command line in this process, for Python's `fgil` console script: the same
//! parser, options and outputs as the binary (`fgil_cli::sim::main_with`).

use crate::errors::{err, Kind};
use pyo3::prelude::*;
use std::ffi::OsString;

/// Runs `fgil-sim` with `argv` (its first element the program's name) and returns its exit
/// status. The command installs its own handlers of SIGINT, SIGTERM and SIGHUP (a stop closes
/// the outputs, as the binary's does): meant for a process that exits after it, the console
/// script. The GIL is released for the run.
#[pyfunction]
pub fn run_cli(py: Python<'_>, argv: Vec<OsString>) -> PyResult<u8> {
    py.detach(|| std::panic::catch_unwind(|| fgil_cli::sim::main_with(argv)))
        .map_err(|_| {
            err(
                Kind::Parameter,
                "fgil-sim failed unexpectedly (a panic): please report it",
            )
        })
}
