//! # fgil-emu
//!
//! An emulated Dynamixel bus of the arm's servos, backed by the simulator, to test the real
//! arm's driver (`fgil-hw`) without hardware: each servo's control table with the e-Manual's
//! defaults, its Bus Watchdog, refusals, mode-switch resets and indirect addresses
//! ([`servo_table`]), its position control ([`servo_firmware`]), the bus serving them with
//! injected faults ([`emulator`]), and the simulated arm behind them ([`sim_servos`]). Apart from fgil-hw so that the driver builds without rapier.
//! See [docs/hardware.md](../../docs/hardware.md).

pub mod emulator;
pub mod servo_firmware;
pub mod servo_table;
pub mod sim_servos;
