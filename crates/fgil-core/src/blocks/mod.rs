//! Discrete-time control blocks. Each block's doc comment gives its difference equation;
//! parameters are fixed at construction, state is cleared by `reset()`, and `step` neither
//! allocates nor reads a clock.

pub mod controller;
pub mod filter;
pub mod observer;
pub mod pid;

pub use controller::{
    ArmParams, ArmState, BilateralController, HybridController, LockedJoint, Reference,
};
pub use filter::{
    Discretization, FirstOrderCoeffs, LowPass, PseudoDifferentiator, TrapezoidalIntegrator,
};
pub use observer::{Dob, FrictionModel, Rfob};
pub use pid::{NnPid, NnPidGains};
