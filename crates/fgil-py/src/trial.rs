//! `load_trial`: one MCAP trial decoded in Rust into numpy arrays.

use crate::errors::log_err;
use fgil_log::read::{read_trial, ColumnKind, ReadOptions};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Returns `(columns, joint_names, metadata, truncated)`; `columns` maps names (with units)
/// to arrays `(N,)` or `(N, W)`.
#[pyfunction]
#[pyo3(signature = (path, allow_truncated=false))]
#[allow(clippy::type_complexity)]
pub fn load_trial<'py>(
    py: Python<'py>,
    path: PathBuf,
    allow_truncated: bool,
) -> PyResult<(
    Bound<'py, PyDict>,
    Vec<String>,
    BTreeMap<String, String>,
    bool,
)> {
    let trial = py
        .detach(|| read_trial(&path, ReadOptions { allow_truncated }))
        .map_err(log_err)?;
    let out = PyDict::new(py);
    for (name, col) in trial.columns {
        let rows = col.rows();
        let arr = match col.kind {
            ColumnKind::F64 => PyArray1::from_vec(py, col.values).into_any(),
            ColumnKind::Bool => {
                let flags: Vec<bool> = col.values.iter().map(|v| *v != 0.0).collect();
                PyArray1::from_vec(py, flags).into_any()
            }
        };
        let arr = if col.width == 1 {
            arr
        } else {
            arr.call_method1("reshape", ((rows, col.width),))?
        };
        out.set_item(name, arr)?;
    }
    Ok((out, trial.joint_names, trial.metadata, trial.truncated))
}
