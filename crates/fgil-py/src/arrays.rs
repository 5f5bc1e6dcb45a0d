//! Numbers in from Python: floats, sequences and numpy arrays, checked once here.

use crate::errors::{err, Kind};
use numpy::{PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBool, PyFloat, PyInt};

static NUMPY: PyOnceLock<Py<PyModule>> = PyOnceLock::new();

fn numpy(py: Python<'_>) -> PyResult<&Bound<'_, PyModule>> {
    Ok(NUMPY
        .get_or_try_init(py, || py.import("numpy").map(Bound::unbind))?
        .bind(py))
}

/// Values and shape of a numeric input (shape `[]` for a scalar).
pub struct Input<T> {
    /// Row-major values.
    pub values: Vec<T>,
    /// numpy shape.
    pub shape: Vec<usize>,
    /// The input was a Python number, not an array.
    pub scalar: bool,
}

fn as_array<'py>(obj: &Bound<'py, PyAny>, dtype: &str, what: &str) -> PyResult<Bound<'py, PyAny>> {
    let np = numpy(obj.py())?;
    let arr = if obj.hasattr("dtype")? {
        obj.clone()
    } else {
        np.call_method1("asarray", (obj,)).map_err(|e| {
            err(
                Kind::DType,
                format!("{what}: cannot read {} as numbers: {e}", type_name(obj)),
            )
        })?
    };
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u") {
        let dt = arr.getattr("dtype")?.str()?.to_string();
        return Err(err(
            Kind::DType,
            format!("{what}: expected real numbers ({dtype}), got an array of dtype {dt}"),
        ));
    }
    np.call_method1("ascontiguousarray", (arr, dtype))
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "object".into())
}

macro_rules! reader {
    ($name:ident, $t:ty, $dtype:literal) => {
        /// Reads `obj` (a real number, a sequence or an array of any real dtype) as
        #[doc = concat!("`", $dtype, "`")]
        /// values; other kinds raise `DTypeError` naming `what`.
        pub fn $name(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Input<$t>> {
            if obj.is_instance_of::<PyBool>() {
                return Err(err(
                    Kind::DType,
                    format!("{what}: expected a real number, got a bool"),
                ));
            }
            if obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyInt>() {
                let v: f64 = obj.extract()?;
                return Ok(Input {
                    values: vec![v as $t],
                    shape: vec![],
                    scalar: true,
                });
            }
            let arr = as_array(obj, $dtype, what)?;
            let arr = arr.cast_into::<PyArrayDyn<$t>>()?;
            let ro: PyReadonlyArrayDyn<$t> = arr.readonly();
            let shape = ro.shape().to_vec();
            let values = ro
                .as_slice()
                .map(<[$t]>::to_vec)
                .unwrap_or_else(|_| ro.as_array().iter().copied().collect());
            Ok(Input {
                values,
                shape,
                scalar: false,
            })
        }
    };
}

reader!(read_f64, f64, "float64");

/// Shape as Python writes it: `(35,)`, `(N, 35)`.
pub fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|n| n.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}
