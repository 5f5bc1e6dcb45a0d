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
mod policy;
mod robot;
#[cfg(feature = "sim")]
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
    #[cfg(feature = "sim")]
    sim::register(m)?;
    Ok(())
}
