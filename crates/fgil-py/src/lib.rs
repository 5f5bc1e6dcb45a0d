//! The native module `fgil._fgil`. The public API is the pure-Python package `fgil`
//! (`python/fgil`), which wraps these classes; see `docs/python.md`.
//!
//! No panic reaches Python: every fallible call returns a `PyErr` built in [`errors`].

mod arrays;
mod blocks;
mod errors;
mod policy;
mod robot;
mod sim;
mod trial;

use pyo3::prelude::*;

#[pymodule]
fn _fgil(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // The constants Python defaults derive from, from their one source in fgil-core.
    let g = fgil_core::blocks::pid::NnPidGains::PAPER;
    m.add("PAPER_PID_GAINS", (g.kp, g.ki, g.kd))?;
    m.add(
        "NN_PERIOD_SECS",
        fgil_core::schedule::Rates::default().nn_period_secs(),
    )?;
    errors::register(m)?;
    m.add_class::<policy::Policy>()?;
    m.add_class::<blocks::Filter>()?;
    m.add_class::<blocks::NnPid>()?;
    m.add_class::<robot::Robot>()?;
    m.add_function(wrap_pyfunction!(blocks::zero_phase_low_pass, m)?)?;
    m.add_function(wrap_pyfunction!(trial::load_trial, m)?)?;
    m.add_function(wrap_pyfunction!(sim::collect, m)?)?;
    m.add_function(wrap_pyfunction!(sim::teach, m)?)?;
    m.add_function(wrap_pyfunction!(sim::render, m)?)?;
    m.add_function(wrap_pyfunction!(sim::run, m)?)?;
    m.add_function(wrap_pyfunction!(sim::experiment, m)?)?;
    Ok(())
}
