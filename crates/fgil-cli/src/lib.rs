//! The command lines of `fgil-sim` and `fgil-hw`, as a library so that both binaries share
//! one declaration of a run's settings and a test can compare what each command takes.

pub mod args;
pub mod gains;
#[path = "bin/fgil-hw/args.rs"]
pub mod hw_args;
pub mod run_settings;

#[cfg(test)]
mod same_options;
