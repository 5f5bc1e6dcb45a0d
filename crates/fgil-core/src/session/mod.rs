//! One autonomous session for every plant: [`RunSettings`] (what a user chooses: the PID and
//! its form, hold or slide, the OOD guard, brake and settle) and [`Session`] (the builder that
//! turns a lower layer, those settings, an upper-layer record and the plant's primed
//! observers into the loop, the runtime and the controller). The simulator, the hardware,
//! batches, the study, the stability map, the CLI and Python all build their runs here, so a
//! run on the arm is the run in simulation with another plant and another clock.

mod builder;
mod settings;

pub use builder::{RecordView, Session, SessionSpec};
pub use settings::RunSettings;
