//! The native module `fgil._fgil`. The public API is the pure-Python package `fgil`
//! (`python/fgil`), which wraps these classes; see `docs/python.md`.
//!
//! Without the default feature `sim` the module has no simulator (`fgil.sim`) and builds
//! without rapier: blocks, the robot model, the policy and the log reader only.
//!
//! No panic reaches Python: every fallible call returns a `PyErr` built in [`errors`].

mod arrays;
mod blocks;
mod errors;
mod plan;
mod policy;
mod profile;
mod robot;
mod settings;
#[cfg(feature = "sim")]
mod sim;
mod trial;

use pyo3::prelude::*;

/// The constants Python's defaults derive from, from their one source: fgil-core's method
/// constants, the servo models' units and the network's layout (an arm's numbers are its
/// `RobotProfile`'s).
fn add_profile(m: &Bound<'_, PyModule>) -> PyResult<()> {
    use pyo3::types::PyTuple;
    let py = m.py();
    let g = fgil_core::blocks::pid::PAPER_PID_GAINS;
    m.add("PAPER_PID_GAINS", (g.kp_rad_per_rad, g.ki_per_s, g.kd_secs))?;
    m.add(
        "PID_DERIVATIVE_CUTOFF_HZ",
        fgil_core::blocks::pid::PID_DERIVATIVE_CUTOFF_HZ,
    )?;
    let rates = fgil_core::schedule::Rates::default();
    m.add("CONTROL_PERIOD_SECS", rates.control_period_secs)?;
    m.add("NN_PERIOD_SECS", rates.nn_period_secs())?;
    m.add("UPPER_CHUNK_STEPS", rates.upper_every_nn)?;
    m.add("DEFAULT_ROBOT", fgil_core::robot::DEFAULT_ROBOT)?;
    m.add(
        "ENCODER_PULSES_PER_REV",
        fgil_core::robot::servo_model::PULSES_PER_REV,
    )?;
    m.add(
        "VELOCITY_LSB_RPM",
        fgil_core::robot::servo_model::VELOCITY_LSB_RPM,
    )?;
    m.add(
        "CURRENT_LSB_A",
        fgil_core::robot::servo_model::CURRENT_LSB_A,
    )?;
    m.add(
        "INPUT_ORDER",
        PyTuple::new(py, fgil_core::nn::weights::INPUT_ORDER)?,
    )?;
    m.add(
        "OUTPUT_ORDER",
        PyTuple::new(py, fgil_core::nn::weights::OUTPUT_ORDER)?,
    )?;
    Ok(())
}

#[pymodule]
fn _fgil(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    add_profile(m)?;
    errors::register(m)?;
    m.add_class::<policy::Policy>()?;
    m.add_class::<blocks::Filter>()?;
    m.add_class::<blocks::NnPid>()?;
    m.add_class::<robot::Robot>()?;
    m.add_class::<profile::RobotProfile>()?;
    m.add_class::<settings::PidGains>()?;
    m.add_class::<settings::RunSettings>()?;
    m.add_function(wrap_pyfunction!(blocks::zero_phase_low_pass, m)?)?;
    m.add_function(wrap_pyfunction!(trial::load_trial, m)?)?;
    m.add_function(wrap_pyfunction!(trial::write_trial, m)?)?;
    #[cfg(feature = "sim")]
    sim::register(m)?;
    plan::register(m)?;
    Ok(())
}
