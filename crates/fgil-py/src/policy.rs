//! `fgil._fgil.Policy`: a weight file run by the runtime's own kernels.

use crate::arrays::{read_f32, shape_str};
use crate::errors::{core_err, err, Kind};
use fgil_core::nn::{Architecture, KernelOptions, Lstm, Mlp, WeightFile};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use std::collections::BTreeMap;
use std::path::PathBuf;

enum Net {
    Mlp(Mlp),
    Lstm(Lstm),
}

/// A lower-layer network loaded from an FGIL weight file.
#[pyclass(module = "fgil._fgil")]
pub struct Policy {
    net: Net,
    metadata: BTreeMap<String, String>,
    path: PathBuf,
    input_dim: usize,
    output_dim: usize,
}

impl Policy {
    /// Checks `x` as one input `(D,)` or a batch `(N, D)`; returns the row count (None: one row).
    fn rows(&self, shape: &[usize], what: &str) -> PyResult<Option<usize>> {
        let d = self.input_dim;
        match shape {
            [n] if *n == d => Ok(None),
            [n, m] if *m == d => Ok(Some(*n)),
            _ => Err(err(
                Kind::Shape,
                format!(
                    "{what}: expected shape ({d},) or (N, {d}), got {}",
                    shape_str(shape)
                ),
            )),
        }
    }

    fn run(
        &mut self,
        py: Python<'_>,
        x: &Bound<'_, PyAny>,
        normalized: bool,
    ) -> PyResult<Py<PyAny>> {
        let input = read_f32(x, "policy input")?;
        let rows = self.rows(&input.shape, "policy input")?;
        let n = rows.unwrap_or(1);
        let mut y = vec![0f32; n * self.output_dim];
        let (din, dout) = (self.input_dim, self.output_dim);
        let net = &mut self.net;
        let xs = &input.values;
        py.detach(|| -> fgil_core::Result<()> {
            match net {
                Net::Mlp(m) if normalized => {
                    for (x, y) in xs.chunks_exact(din).zip(y.chunks_exact_mut(dout)) {
                        m.forward_normalized(x, y)?;
                    }
                    Ok(())
                }
                Net::Mlp(m) if n == 1 => m.forward(xs, &mut y),
                Net::Mlp(m) => m.forward_batch(xs, &mut y),
                Net::Lstm(l) => {
                    for (x, y) in xs.chunks_exact(din).zip(y.chunks_exact_mut(dout)) {
                        if normalized {
                            l.step_normalized(x, y)?;
                        } else {
                            l.step(x, y)?;
                        }
                    }
                    Ok(())
                }
            }
        })
        .map_err(core_err)?;
        let arr = PyArray1::from_vec(py, y);
        Ok(match rows {
            None => arr.into_any().unbind(),
            Some(n) => arr.reshape([n, dout])?.into_any().unbind(),
        })
    }
}

#[pymethods]
impl Policy {
    /// Reads and checks a weight file; `architecture` ("mlp" or "lstm"), if given, must match.
    #[staticmethod]
    #[pyo3(signature = (path, architecture=None))]
    fn load(py: Python<'_>, path: PathBuf, architecture: Option<&str>) -> PyResult<Self> {
        let file = py.detach(|| WeightFile::read(&path)).map_err(core_err)?;
        let arch = file.meta.architecture;
        if let Some(want) = architecture {
            if want != arch.as_str() {
                return Err(err(
                    Kind::Weights,
                    format!(
                        "weights {}: a {} network, not the {want} asked for",
                        path.display(),
                        arch.as_str()
                    ),
                ));
            }
        }
        let metadata = file.meta.raw.clone();
        let (input_dim, output_dim) = (file.meta.input_dim(), file.meta.output_dim());
        let options = KernelOptions::default();
        let net = match arch {
            Architecture::Mlp => Net::Mlp(Mlp::from_file(file, options).map_err(core_err)?),
            Architecture::Lstm => Net::Lstm(Lstm::from_file(file, options).map_err(core_err)?),
        };
        Ok(Self {
            net,
            metadata,
            path,
            input_dim,
            output_dim,
        })
    }

    /// Physical-unit input `(D,)` or `(N, D)` → output `(O,)` or `(N, O)`. An LSTM steps
    /// through the rows in order, carrying its state (call `reset` between sequences).
    fn predict(&mut self, py: Python<'_>, x: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        self.run(py, x, false)
    }

    /// As `predict`, in normalized units (no normalization inside): what PyTorch's forward sees.
    fn predict_normalized(&mut self, py: Python<'_>, x: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        self.run(py, x, true)
    }

    /// Clears an LSTM's state (no effect on an MLP).
    fn reset(&mut self) {
        if let Net::Lstm(l) = &mut self.net {
            l.reset();
        }
    }

    /// The file's metadata as stored (strings; JSON for structured values).
    #[getter]
    fn raw_metadata(&self) -> BTreeMap<String, String> {
        self.metadata.clone()
    }

    /// "mlp" or "lstm".
    #[getter]
    fn architecture(&self) -> &'static str {
        match self.net {
            Net::Mlp(_) => "mlp",
            Net::Lstm(_) => "lstm",
        }
    }

    /// Input width.
    #[getter]
    fn input_dim(&self) -> usize {
        self.input_dim
    }

    /// Output width.
    #[getter]
    fn output_dim(&self) -> usize {
        self.output_dim
    }

    /// The file it was read from.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }
}
