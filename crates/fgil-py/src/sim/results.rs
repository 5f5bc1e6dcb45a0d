//! The simulator's results as Python objects: frozen classes (`fgil.sim.TrialSummary`, …)
//! with one read-only, typed attribute per field of the Rust type they mirror. A mirror is
//! built by destructuring its source completely, so a field added in Rust and not here does
//! not compile. `summary.json`, `manifest.json` and `results.json` stay the serde form of the
//! same data.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use std::path::PathBuf;

/// A Rust value and the value Python sees.
pub trait Mirror {
    /// The Python-facing type.
    type Py;
    /// The value Python sees.
    fn mirror(self) -> Self::Py;
}

macro_rules! same {
    ($($t:ty),*) => {$(
        impl Mirror for $t {
            type Py = $t;
            fn mirror(self) -> $t {
                self
            }
        }
    )*};
}
same!(f64, u64, u32, bool, String, PathBuf);

impl<T: Mirror> Mirror for Option<T> {
    type Py = Option<T::Py>;
    fn mirror(self) -> Self::Py {
        self.map(Mirror::mirror)
    }
}

impl<T: Mirror> Mirror for Vec<T> {
    type Py = Vec<T::Py>;
    fn mirror(self) -> Self::Py {
        self.into_iter().map(Mirror::mirror).collect()
    }
}

impl<T: Mirror, const N: usize> Mirror for [T; N] {
    type Py = Vec<T::Py>;
    fn mirror(self) -> Self::Py {
        self.into_iter().map(Mirror::mirror).collect()
    }
}

/// `Name(field=value, …)`, as a dataclass prints.
fn repr(obj: &Bound<'_, PyAny>, fields: &[&str]) -> PyResult<String> {
    let parts = fields
        .iter()
        .map(|f| Ok(format!("{f}={}", obj.getattr(*f)?.repr()?)))
        .collect::<PyResult<Vec<_>>>()?;
    Ok(format!("{}({})", obj.get_type().name()?, parts.join(", ")))
}

/// A field's value with nested results (alone or in lists) as dicts.
fn plain(value: Bound<'_, PyAny>) -> PyResult<Bound<'_, PyAny>> {
    if let Ok(list) = value.cast::<PyList>() {
        let items = list.iter().map(plain).collect::<PyResult<Vec<_>>>()?;
        return Ok(PyList::new(value.py(), items)?.into_any());
    }
    if value.get_type().module()?.to_cow()? == "fgil.sim" && value.hasattr("to_dict")? {
        return value.call_method0("to_dict");
    }
    Ok(value)
}

/// The hash of the fields' values (lists as tuples): equal results hash equal, as a frozen
/// dataclass's do.
fn hash(obj: &Bound<'_, PyAny>, fields: &[&str]) -> PyResult<isize> {
    let py = obj.py();
    let values = fields
        .iter()
        .map(|f| {
            let v = obj.getattr(*f)?;
            match v.cast::<PyList>() {
                Ok(list) => Ok(PyTuple::new(py, list.iter())?.into_any()),
                Err(_) => Ok(v),
            }
        })
        .collect::<PyResult<Vec<_>>>()?;
    PyTuple::new(py, values)?.hash()
}

fn to_dict<'py>(obj: &Bound<'py, PyAny>, fields: &[&str]) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(obj.py());
    for f in fields {
        dict.set_item(*f, plain(obj.getattr(*f)?)?)?;
    }
    Ok(dict)
}

/// Declares a result class mirroring `$src`, field for field.
macro_rules! result_class {
    (
        $(#[$meta:meta])*
        $name:ident mirrors $src:path {
            $( $(#[$fmeta:meta])* $field:ident : $ty:ty ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        #[pyclass(module = "fgil.sim", frozen, get_all, eq)]
        #[derive(Debug, Clone, PartialEq)]
        pub struct $name {
            $( $(#[$fmeta])* pub $field: $ty, )*
        }

        #[pymethods]
        impl $name {
            fn __repr__(slf: &Bound<'_, Self>) -> PyResult<String> {
                repr(slf.as_any(), &[$(stringify!($field)),*])
            }

            fn __hash__(slf: &Bound<'_, Self>) -> PyResult<isize> {
                hash(slf.as_any(), &[$(stringify!($field)),*])
            }

            // Immutable: a copy is the object itself (so `dataclasses.asdict` and `copy` work).
            fn __copy__(slf: Py<Self>) -> Py<Self> {
                slf
            }

            fn __deepcopy__(slf: Py<Self>, _memo: &Bound<'_, PyAny>) -> Py<Self> {
                slf
            }

            /// The fields as a dict; nested results become dicts too.
            fn to_dict<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
                to_dict(slf.as_any(), &[$(stringify!($field)),*])
            }
        }

        impl Mirror for $src {
            type Py = $name;
            fn mirror(self) -> $name {
                let $src { $($field),* } = self;
                $name { $($field: $field.mirror()),* }
            }
        }
    };
}

result_class! {
    /// What a simulated trial did (the numbers `fgil-sim teach` and `collect` print).
    TrialSummary mirrors fgil_sim::trial_summary::TrialSummary {
        /// Simulated duration [s].
        secs: f64,
        /// Ticks run.
        ticks: u64,
        /// Ticks with ink.
        ink_ticks: u64,
        /// Largest nib normal force [N].
        peak_normal_n: f64,
        /// Largest |θ_l − θ_f| over the learned axes while the pen was up [rad]
        /// (teleoperation).
        max_free_tracking_rad: f64,
        /// Mean of the RFOB's normal force at the nib over steady contact [N].
        steady_rfob_normal_n: f64,
        /// Mean true normal force over the same ticks [N].
        steady_true_normal_n: f64,
        /// Ticks counted as steady contact (nib speed < 2 mm/s, N > 0.5 N).
        steady_ticks: u64,
        /// Teleoperation in contact: mean |τ^res_l + τ^res_f| / mean |τ^res_f| (0 = perfect
        /// action–reaction).
        action_reaction_residual: f64,
        /// Whether a signal stopped the trial early.
        interrupted: bool,
        /// Why the safety supervisor stopped the demonstration, if it did.
        fault: Option<String>,
    }
}

result_class! {
    /// One entry of a dataset's `manifest.json`.
    ManifestEntry mirrors fgil_study::session::ManifestEntry {
        /// File name inside the dataset directory.
        file: String,
        /// Shape drawn.
        shape: String,
        /// Board height [m].
        height_m: f64,
        /// Trial number within its (shape, height) group, 0..5.
        trial: u32,
        /// Seed of the human variation.
        seed: u64,
        /// `train` or `validation`.
        split: String,
        /// What the trial did.
        summary: TrialSummary,
    }
}

result_class! {
    /// A drawing scored against its reference (lengths in mm).
    DrawingMetrics mirrors fgil_study::metrics::DrawingMetrics {
        /// |A ∩ B| / |A ∪ B| of the binary ink rasters (0.25 mm pixels).
        iou: f64,
        /// |A ∩ B| / |B|: the share of the reference's ink that was drawn over.
        ink_coverage: f64,
        /// Symmetric Chamfer distance [mm]; None when either drawing is empty.
        chamfer_mm: Option<f64>,
    }
}

result_class! {
    /// Tick timing of the control code (observers, NN step, controller) [µs].
    TickTiming mirrors fgil_sim::autonomous::TickTiming {
        /// Mean [µs].
        mean_us: f64,
        /// 99th percentile [µs].
        p99_us: f64,
        /// Largest [µs].
        max_us: f64,
        /// Ticks over the 2 ms budget.
        missed: u64,
    }
}

result_class! {
    /// The run-to-run variation of an autonomous run, from its seed.
    RunVariation mirrors fgil_sim::autonomous::RunVariation {
        /// Start-angle offset per axis [rad] (8 axes).
        start_offset_rad: Vec<f64>,
        /// Coulomb friction scale (0.8–1.2).
        coulomb_scale: f64,
        /// Board height offset [m].
        board_offset_m: f64,
    }
}

result_class! {
    /// One network input channel that left the training range.
    OodChannel mirrors fgil_sim::autonomous::OodChannel {
        /// `block[joint]`.
        name: String,
        /// NN steps it spent out.
        nn_steps: u64,
        /// Largest distance from the training mean [training σ].
        max_sigma: f64,
    }
}

result_class! {
    /// What the out-of-distribution guard saw during a network run.
    OodSummary mirrors fgil_sim::autonomous::OodSummary {
        /// A channel is out beyond this many training σ.
        threshold_sigma: f64,
        /// NN steps checked.
        nn_steps: u64,
        /// NN steps with some input out of distribution.
        nn_steps_flagged: u64,
        /// The channels that went out, worst first.
        channels: Vec<OodChannel>,
    }
}

result_class! {
    /// An autonomous run's own account.
    AutoSummary mirrors fgil_sim::autonomous::AutoSummary {
        /// Largest |τ^ref| per axis [N·m].
        peak_tau_nm: Vec<f64>,
        /// Largest normal force on the nib [N].
        peak_normal_n: f64,
        /// Ticks that laid ink.
        ink_ticks: u64,
        /// Ticks in which some axis saturated.
        saturated_ticks: u64,
        /// Simulated time [s].
        secs: f64,
        /// Ticks run.
        ticks: u64,
        /// Timing of the control code.
        timing: TickTiming,
        /// Wall-clock real-time factor of the whole loop.
        real_time_factor: f64,
        /// Why the runtime stopped the arm, if it did.
        fault: Option<String>,
        /// Stopped by a signal (the log is closed and readable).
        interrupted: bool,
        /// The run's variation (None: playback).
        variation: Option<RunVariation>,
        /// What the out-of-distribution guard saw (network runs only).
        ood: Option<OodSummary>,
    }
}

result_class! {
    /// A run scored against its upper layer's record, and what the run itself reported.
    RunSummary mirrors fgil_study::runs::RunSummary {
        /// Drawing metrics against the upper layer's drawing.
        drawing: DrawingMetrics,
        /// RMSE of the nib's x trace against the upper layer's [mm].
        x_rmse_mm: Option<f64>,
        /// The run's own account.
        run: AutoSummary,
    }
}

result_class! {
    /// What an autonomous run wrote (`summary.json` is its JSON form, flattened).
    RunOutput mirrors fgil_study::runs::RunOutput {
        /// The driver, in words.
        driver: String,
        /// The upper-layer record.
        upper: PathBuf,
        /// The weight file (None: playback).
        model: Option<PathBuf>,
        /// Board height [m].
        height_m: f64,
        /// Seed.
        seed: u64,
        /// The log.
        mcap: PathBuf,
        /// The overlay.
        png: PathBuf,
        /// What happened.
        summary: RunSummary,
    }
}

result_class! {
    /// One finished run of an experiment (a row of `results.json`).
    ResultRow mirrors fgil_study::experiment::ResultRow {
        /// gains / compare / generalize.
        experiment: String,
        /// Sweep name (gains) or "".
        group: String,
        /// Drawing key.
        drawing: String,
        /// Board height [mm].
        height_mm: u32,
        /// Driver key (`mlp_pid`, `kp_1.6`, …).
        driver: String,
        /// Seed.
        seed: u64,
        /// IoU.
        iou: f64,
        /// Chamfer distance [mm].
        chamfer_mm: Option<f64>,
        /// x RMSE [mm].
        x_rmse_mm: Option<f64>,
        /// Ink coverage.
        ink_coverage: f64,
        /// Peak |τ^ref| over the axes [N·m].
        peak_tau_nm: f64,
        /// Fault, if any.
        fault: Option<String>,
        /// The run's directory, relative to the experiment's output directory.
        dir: String,
    }
}

/// Adds the result classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<TrialSummary>()?;
    m.add_class::<ManifestEntry>()?;
    m.add_class::<DrawingMetrics>()?;
    m.add_class::<TickTiming>()?;
    m.add_class::<RunVariation>()?;
    m.add_class::<OodChannel>()?;
    m.add_class::<OodSummary>()?;
    m.add_class::<AutoSummary>()?;
    m.add_class::<RunSummary>()?;
    m.add_class::<RunOutput>()?;
    m.add_class::<ResultRow>()?;
    Ok(())
}
