//! The exception hierarchy, defined here once and re-exported by `fgil`:
//!
//! ```text
//! FgilError(Exception)
//! ├── ShapeError(FgilError, ValueError)      an array of the wrong shape
//! ├── DTypeError(FgilError, TypeError)       an array of the wrong kind of number
//! ├── NonFiniteError(FgilError, ValueError)  NaN or ±inf where a number is needed
//! ├── ParameterError(FgilError, ValueError)  a setting outside its range
//! ├── UrdfError(FgilError)                   a robot description (URDF or robot profile) that
//! │                                          cannot be read or modelled
//! ├── WeightsError(FgilError)                a weight file missing, corrupt or mismatched
//! └── LogError(FgilError)                    an MCAP log (or a dataset's manifest) missing,
//!                                            corrupt, or unwritable
//! ```
//!
//! Every Rust error reaching Python goes through [`core_err`], [`log_err`] or, for the
//! simulator's, the study's and the planner's, `ToPyErr`; the pure-Python modules of `fgil`
//! raise the same classes.

use fgil_core::CoreError;
use pyo3::exceptions::{PyException, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

/// The exception classes, in the order of the module docs.
pub struct Exceptions {
    base: Py<PyType>,
    shape: Py<PyType>,
    dtype: Py<PyType>,
    non_finite: Py<PyType>,
    parameter: Py<PyType>,
    urdf: Py<PyType>,
    weights: Py<PyType>,
    log: Py<PyType>,
}

static EXCEPTIONS: PyOnceLock<Exceptions> = PyOnceLock::new();

/// Which class an error is raised as.
#[derive(Debug, Clone, Copy)]
pub enum Kind {
    /// `ShapeError`.
    Shape,
    /// `DTypeError`.
    DType,
    /// `NonFiniteError`.
    NonFinite,
    /// `ParameterError`.
    Parameter,
    /// `UrdfError`.
    Urdf,
    /// `WeightsError`.
    Weights,
    /// `LogError`.
    Log,
}

fn new_class<'py>(
    py: Python<'py>,
    name: &str,
    bases: Vec<Bound<'py, PyType>>,
    doc: &str,
) -> PyResult<Py<PyType>> {
    let dict = PyDict::new(py);
    dict.set_item("__module__", "fgil")?;
    dict.set_item("__doc__", doc)?;
    let bases = PyTuple::new(py, bases)?;
    let cls = py.get_type::<PyType>().call1((name, bases, dict))?;
    Ok(cls.cast_into::<PyType>()?.unbind())
}

fn build(py: Python<'_>) -> PyResult<Exceptions> {
    let base = new_class(
        py,
        "FgilError",
        vec![py.get_type::<PyException>()],
        "Base class of every error FGIL raises.",
    )?;
    let b = || base.bind(py).clone();
    let value = || py.get_type::<PyValueError>();
    Ok(Exceptions {
        shape: new_class(py, "ShapeError", vec![b(), value()], "An array has the wrong shape; the message names the expected one.")?,
        dtype: new_class(py, "DTypeError", vec![b(), py.get_type::<PyTypeError>()], "An array holds the wrong kind of values (e.g. strings or complex numbers).")?,
        non_finite: new_class(py, "NonFiniteError", vec![b(), value()], "A NaN or infinite value where a finite number is needed.")?,
        parameter: new_class(py, "ParameterError", vec![b(), value()], "A parameter outside its valid range.")?,
        urdf: new_class(py, "UrdfError", vec![b()], "A robot description (a URDF or a robot profile) that cannot be read or modelled; the message names the file and, for a profile, the key.")?,
        weights: new_class(py, "WeightsError", vec![b()], "A weight file that is missing, corrupt or does not match the runtime; the message names the file.")?,
        log: new_class(py, "LogError", vec![b()], "An MCAP log (or a dataset's manifest) that is missing, corrupt, truncated or cannot be written; the message names the file.")?,
        base,
    })
}

/// The classes (created on first use).
pub fn exceptions(py: Python<'_>) -> PyResult<&Exceptions> {
    EXCEPTIONS.get_or_try_init(py, || build(py))
}

/// Adds the classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let e = exceptions(py)?;
    for (name, cls) in [
        ("FgilError", &e.base),
        ("ShapeError", &e.shape),
        ("DTypeError", &e.dtype),
        ("NonFiniteError", &e.non_finite),
        ("ParameterError", &e.parameter),
        ("UrdfError", &e.urdf),
        ("WeightsError", &e.weights),
        ("LogError", &e.log),
    ] {
        m.add(name, cls.bind(py))?;
    }
    Ok(())
}

/// An error of class `kind` with `message`.
pub fn err(kind: Kind, message: impl Into<String>) -> PyErr {
    let message = message.into();
    Python::attach(|py| match exceptions(py) {
        Ok(e) => {
            let cls = match kind {
                Kind::Shape => &e.shape,
                Kind::DType => &e.dtype,
                Kind::NonFinite => &e.non_finite,
                Kind::Parameter => &e.parameter,
                Kind::Urdf => &e.urdf,
                Kind::Weights => &e.weights,
                Kind::Log => &e.log,
            };
            PyErr::from_type(cls.bind(py).clone(), message)
        }
        Err(e) => e,
    })
}

/// Maps a core error to its class.
pub fn core_err(e: CoreError) -> PyErr {
    let kind = match &e {
        CoreError::NonFinite { .. } => Kind::NonFinite,
        CoreError::InvalidParameter { .. } => Kind::Parameter,
        CoreError::Shape { .. } => Kind::Shape,
        CoreError::Urdf { .. } | CoreError::Profile { .. } => Kind::Urdf,
        CoreError::Weights { .. } => Kind::Weights,
        CoreError::Unreachable(_) => Kind::Parameter,
    };
    err(kind, e.to_string())
}

/// Maps a log error to its class: a file's problem is a `LogError`, a valid log without what a
/// trial needs is a `ParameterError` (as the simulator maps the same error).
pub fn log_err(e: fgil_log::LogError) -> PyErr {
    match e {
        fgil_log::LogError::File { .. } => err(Kind::Log, e.to_string()),
        fgil_log::LogError::Content(_) => err(Kind::Parameter, e.to_string()),
    }
}

/// Maps a simulator error to its class.
#[cfg(feature = "sim")]
pub fn sim_err(e: fgil_sim::SimError) -> PyErr {
    use fgil_sim::SimError;
    match e {
        SimError::Core(c) => core_err(c),
        SimError::Urdf(_) => err(Kind::Urdf, e.to_string()),
        SimError::Log { .. } => err(Kind::Log, e.to_string()),
        SimError::Config(_) | SimError::Font(_) => err(Kind::Parameter, e.to_string()),
    }
}

/// An error of the simulator's crates as its Python class: the simulator's, the study's and
/// the planner's each map here (a setting out of range: `ParameterError`; a file: `LogError`;
/// what the simulator carries inside: as [`sim_err`]).
#[cfg(feature = "sim")]
pub trait ToPyErr {
    /// The Python exception.
    fn to_py(self) -> PyErr;
}

#[cfg(feature = "sim")]
impl ToPyErr for fgil_sim::SimError {
    fn to_py(self) -> PyErr {
        sim_err(self)
    }
}

#[cfg(feature = "sim")]
impl ToPyErr for fgil_study::error::StudyError {
    fn to_py(self) -> PyErr {
        use fgil_study::error::StudyError;
        match self {
            StudyError::Sim(e) => sim_err(e),
            StudyError::File { .. } => err(Kind::Log, self.to_string()),
            StudyError::Config(_) => err(Kind::Parameter, self.to_string()),
        }
    }
}

#[cfg(feature = "sim")]
impl ToPyErr for fgil_plan::error::PlanError {
    fn to_py(self) -> PyErr {
        use fgil_plan::error::PlanError;
        match self {
            PlanError::Sim(e) => sim_err(e),
            PlanError::File { .. } => err(Kind::Log, self.to_string()),
            PlanError::Config(_) => err(Kind::Parameter, self.to_string()),
        }
    }
}

/// An operating-system failure (e.g. no thread could be started) as Python's `OSError`, with
/// what was being done.
#[cfg(feature = "sim")]
pub fn os_err(doing: &str, e: std::io::Error) -> PyErr {
    pyo3::exceptions::PyOSError::new_err(format!("{doing}: {e}"))
}
