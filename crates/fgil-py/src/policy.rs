//! `fgil._fgil.Policy`: a weight file run by the runtime's own kernels.

use crate::arrays::{read_f64, shape_str};
use crate::errors::{core_err, err, Kind};
use fgil_core::nn::{Architecture, KernelOptions, WeightFile};
use fgil_core::runtime::LowerLayer;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard, TryLockError};

/// Rows per block of a batch: bounds the kernel's scratch (the MLP's batch buffers grow with
/// the rows it is given) and lets Ctrl-C interrupt a long `predict` between blocks.
const BLOCK_ROWS: usize = 4096;

/// A lower-layer network loaded from an FGIL weight file.
///
/// Shared between Python threads: the network sits behind a mutex. An MLP is memoryless, so
/// concurrent calls simply take turns (the GIL is released while waiting and computing). An
/// LSTM carries state from call to call: two threads stepping it at once would interleave
/// their sequences, so a second concurrent call is refused with a `ParameterError`.
#[pyclass(module = "fgil._fgil", frozen)]
pub struct Policy {
    net: Mutex<LowerLayer>,
    architecture: Architecture,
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

    fn run(&self, py: Python<'_>, x: &Bound<'_, PyAny>, normalized: bool) -> PyResult<Py<PyAny>> {
        // Read in f64 and narrowed here, so that a finite value beyond float32's range is
        // named as such, not as the inf a cast would make of it (issue 13).
        let input = read_f64(x, "policy input")?;
        let rows = self.rows(&input.shape, "policy input")?;
        let (din, dout) = (self.input_dim, self.output_dim);
        // The whole batch is checked before any row runs: an LSTM must not advance its state
        // through rows 0..k and then fail on row k.
        let bad = |v: f64| !v.is_finite() || v.abs() > f64::from(f32::MAX);
        if let Some(i) = input.values.iter().position(|&v| bad(v)) {
            let v = input.values[i];
            let what = if v.is_finite() {
                "beyond float32's range (±3.4e38)"
            } else {
                "non-finite"
            };
            return Err(err(
                Kind::NonFinite,
                format!(
                    "policy input: {what} value {v:?} at row {}, column {} (nothing was run)",
                    i / din,
                    i % din
                ),
            ));
        }
        let values: Vec<f32> = input.values.iter().map(|&v| v as f32).collect();
        let n = rows.unwrap_or(1);
        let mut y = vec![0f32; n * dout];
        let xs = &values;
        let ys = &mut y;
        py.detach(|| -> PyResult<()> {
            let mut net = self.acquire()?;
            let blocks = n.div_ceil(BLOCK_ROWS);
            for (xb, yb) in xs
                .chunks(BLOCK_ROWS * din)
                .zip(ys.chunks_mut(BLOCK_ROWS * dout))
            {
                run_block(&mut net, xb, yb, din, dout, normalized, n == 1).map_err(core_err)?;
                // Between blocks of a long batch only (the single-row path stays GIL-free).
                // Ctrl-C there leaves an LSTM advanced through the blocks already run.
                if blocks > 1 {
                    Python::attach(|py| py.check_signals())?;
                }
            }
            Ok(())
        })?;
        let arr = PyArray1::from_vec(py, y);
        Ok(match rows {
            None => arr.into_any().unbind(),
            Some(n) => arr.reshape([n, dout])?.into_any().unbind(),
        })
    }

    /// The network, for this call (without the GIL): an MLP waits its turn, a busy LSTM refuses.
    fn acquire(&self) -> PyResult<MutexGuard<'_, LowerLayer>> {
        let poisoned = || {
            err(
                Kind::Parameter,
                "policy: a previous call panicked; load the policy again",
            )
        };
        match self.net.try_lock() {
            Ok(g) => Ok(g),
            Err(TryLockError::Poisoned(_)) => Err(poisoned()),
            Err(TryLockError::WouldBlock) if self.architecture == Architecture::Lstm => Err(err(
                Kind::Parameter,
                "policy: this LSTM is running in another thread; an LSTM carries state \
                 from call to call, so give each thread its own Policy.load(...)",
            )),
            Err(TryLockError::WouldBlock) => self.net.lock().map_err(|_| poisoned()),
        }
    }
}

/// One block of rows through the network.
fn run_block(
    net: &mut LowerLayer,
    xs: &[f32],
    ys: &mut [f32],
    din: usize,
    dout: usize,
    normalized: bool,
    single: bool,
) -> fgil_core::Result<()> {
    let net = net.network_mut();
    match (normalized, single) {
        (true, _) => {
            for (x, y) in xs.chunks_exact(din).zip(ys.chunks_exact_mut(dout)) {
                net.step_normalized(x, y)?;
            }
            Ok(())
        }
        (false, true) => net.step(xs, ys),
        (false, false) => net.step_rows(xs, ys), // the MLP's batched product; the LSTM in order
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
        let net = LowerLayer::from_file(file, KernelOptions::default()).map_err(core_err)?;
        Ok(Self {
            net: Mutex::new(net),
            architecture: arch,
            metadata,
            path,
            input_dim,
            output_dim,
        })
    }

    /// Physical-unit input `(D,)` or `(N, D)` → output `(O,)` or `(N, O)`. An LSTM steps
    /// through the rows in order, carrying its state (call `reset` between sequences).
    fn predict(&self, py: Python<'_>, x: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        self.run(py, x, false)
    }

    /// As `predict`, in normalized units (no normalization inside): what PyTorch's forward sees.
    fn predict_normalized(&self, py: Python<'_>, x: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        self.run(py, x, true)
    }

    /// Clears an LSTM's state (no effect on an MLP).
    fn reset(&self, py: Python<'_>) -> PyResult<()> {
        py.detach(|| {
            self.acquire()?.reset();
            Ok(())
        })
    }

    /// The file's metadata as stored (strings; JSON for structured values).
    #[getter]
    fn raw_metadata(&self) -> BTreeMap<String, String> {
        self.metadata.clone()
    }

    /// "mlp" or "lstm".
    #[getter]
    fn architecture(&self) -> &'static str {
        self.architecture.as_str()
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
