//! The one control loop (issue 10): sense → observers → controller → actuate every control
//! tick, the network every `nn_every_ticks`, a new upper-layer chunk every `upper_every_nn`
//! network steps ([`Rates`](crate::schedule::Rates)), for any [`Plant`] — the simulator or a
//! real arm — with logging through a [`LoopSink`] it calls with plain data after each tick.
//!
//! The loop owns the schedule and its deadline statistics; the plant owns the hardware (or the
//! physics) and the sink owns the log. Time is an argument: a [`Clock`](crate::schedule::Clock)
//! gives each tick's schedule time (simulated or wall), and the compute time of a tick is
//! measured from its sensing to its command.
//!
//! Modes: autonomous (the hierarchical runtime), playback, direct teaching (force-free) and
//! bilateral teleoperation (two arms, [`ControlLoop::with_leader`]).

mod drive;
mod driver;
mod guard;
mod inertia_plant;
mod null_sink;
mod plant;
mod sink;
mod supervisor;

pub use drive::{Drive, TickReference};
pub use driver::{ControlLoop, LoopEnd, NetworkOutput, TickStart, PLANT_FAULT_PREFIX};
pub use inertia_plant::InertiaPlant;
pub use null_sink::NullSink;
pub use plant::{Plant, PlantFault, Tick, FOLLOWER, LEADER};
pub use sink::{LoopSink, NnStep, NnView, TickRecord};
pub use supervisor::{SafetyLimits, Supervisor, Tracked, Watched};
