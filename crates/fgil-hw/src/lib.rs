//! # fgil-hw
//!
//! The real CRANE-X7 on a Dynamixel Protocol 2.0 bus: packets ([`packet`], [`crc`]), the
//! servos' control table and the arm's servo map ([`table`]), a bus master that does not
//! allocate per tick ([`bus`]), the arm as a `Plant` of fgil-core's control loop with its own
//! limits and a watchdog ([`plant`]), calibration ([`identify`]) and the sessions on the arm
//! ([`run`], [`session`]). It builds without the simulator: the emulated bus that tests it
//! is the `fgil-emu` crate.
//! See [docs/hardware.md](../../docs/hardware.md).

pub mod arms;
pub mod bus;
pub mod crc;
pub mod error;
pub mod identify;
mod log_entry;
pub mod log_queue;
#[cfg(test)]
mod log_queue_bench;
#[cfg(test)]
mod no_alloc_tests;
pub mod own_limits;
pub mod packet;
pub mod plant;
pub mod realtime;
pub mod run;
pub mod servo_settings;
pub mod session;
pub mod table;
