//! The simulator's commands for Python. Long runs release the GIL and stop cleanly on
//! Ctrl-C: the main thread polls for signals while a worker simulates. Results come back as
//! the typed classes of [`results`].

mod cli;
mod results;

use crate::errors::{err, Kind, ToPyErr};
use crate::profile::{profile_of, RobotProfile};
use crate::settings::{or_default, RunSettings};
use fgil_sim::scene::Mode;
use fgil_study::session::{Drawing, TrialJob};
use pyo3::prelude::*;
use results::Mirror;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Runs `work` on a thread, polling Python signals; a KeyboardInterrupt sets the stop flag
/// (the work then closes its logs) and is re-raised once the work returns.
fn interruptible<T: Send, E: ToPyErr + Send>(
    py: Python<'_>,
    work: impl FnOnce(&AtomicBool) -> Result<T, E> + Send,
) -> PyResult<T> {
    let stop = AtomicBool::new(false);
    let mut interrupt = None;
    let result = std::thread::scope(|s| -> PyResult<std::thread::Result<Result<T, E>>> {
        // a machine out of threads is an OSError, not a panic across the boundary
        let handle = std::thread::Builder::new()
            .name("fgil-sim".into())
            .spawn_scoped(s, || work(&stop))
            .map_err(|e| crate::errors::os_err("cannot start the simulation's thread", e))?;
        while !handle.is_finished() {
            py.detach(|| std::thread::sleep(Duration::from_millis(20)));
            if let Err(e) = py.check_signals() {
                stop.store(true, Ordering::Relaxed);
                interrupt = Some(e);
            }
        }
        Ok(handle.join())
    });
    if let Some(e) = interrupt {
        return Err(e);
    }
    match result? {
        Ok(r) => r.map_err(ToPyErr::to_py),
        Err(_) => Err(err(
            Kind::Parameter,
            "the simulation thread panicked (a bug: please report)",
        )),
    }
}

/// Records the paper's 70-trial dataset into `out`; returns the manifest entries.
#[pyfunction]
#[pyo3(signature = (out, seed=0, jobs=None, robot=None))]
pub fn collect(
    py: Python<'_>,
    out: PathBuf,
    seed: u64,
    jobs: Option<usize>,
    robot: Option<PyRef<'_, RobotProfile>>,
) -> PyResult<Vec<results::ManifestEntry>> {
    let threads = fgil_study::pool::threads_or_cores(jobs);
    let profile = profile_of(robot.as_deref());
    let manifest = interruptible(py, |stop| {
        fgil_study::session::collect((&profile, &out), seed, threads, stop, &|_, _, _| {})
    })?;
    Ok(manifest.mirror())
}

/// One direct-teaching record to `out` (.mcap) and its ink (.png); returns what it did.
#[pyfunction]
#[pyo3(signature = (out, height_m, text=None, shape=None, char_height_m=fgil_font::DEFAULT_CHAR_HEIGHT_M, seed=0, log_timing=true, robot=None))]
#[allow(clippy::too_many_arguments)]
pub fn teach(
    py: Python<'_>,
    out: PathBuf,
    height_m: f64,
    text: Option<String>,
    shape: Option<String>,
    char_height_m: f64,
    seed: u64,
    log_timing: bool,
    robot: Option<PyRef<'_, RobotProfile>>,
) -> PyResult<results::TrialSummary> {
    let drawing = match (text, shape) {
        (Some(text), None) => Drawing::Text {
            text,
            char_height_m,
        },
        (None, Some(s)) => Drawing::Shape(s),
        _ => return Err(err(Kind::Parameter, "give exactly one of text and shape")),
    };
    let job = TrialJob {
        profile: profile_of(robot.as_deref()),
        mode: Mode::DirectTeaching,
        drawing,
        height_m,
        seed,
        out: out.clone(),
        log_timing,
    };
    let summary = interruptible(py, |stop| {
        let s = fgil_study::session::run_job(&job, stop)?;
        fgil_study::session::render(&out, None, &out.with_extension("png"))?;
        Ok::<_, fgil_study::error::StudyError>(s)
    })?;
    Ok(summary.mirror())
}

/// Draws the ink of `log` (black) over `reference`'s (cyan) into the PNG `out`.
#[pyfunction]
#[pyo3(signature = (log, out, reference=None))]
pub fn render(
    py: Python<'_>,
    log: PathBuf,
    out: PathBuf,
    reference: Option<PathBuf>,
) -> PyResult<()> {
    py.detach(|| fgil_study::session::render(&log, reference.as_deref(), &out))
        .map_err(ToPyErr::to_py)
}

/// How the ink of `log` matches that of `reference` (at the reference's nib width).
#[pyfunction]
pub fn compare_ink(
    py: Python<'_>,
    log: PathBuf,
    reference: PathBuf,
) -> PyResult<results::DrawingMetrics> {
    let m = py
        .detach(|| fgil_study::session::compare_ink(&log, &reference, Default::default()))
        .map_err(ToPyErr::to_py)?;
    Ok(m.mirror())
}

/// An upper layer implemented in Python: `callback(k0) -> (theta, omega)`, each (S, n_axes)
/// [rad, rad/s] for NN steps k0+1 … k0+S. A Python exception becomes an upper-layer fault
/// (the arm brakes to a stop) and is re-raised after the run.
struct PyUpper {
    callback: Py<PyAny>,
    n: usize,
    error: Option<PyErr>,
}

impl fgil_core::runtime::UpperLayer for PyUpper {
    fn n_dof(&self) -> usize {
        self.n
    }

    fn chunk(
        &mut self,
        k0: u64,
        theta_rad: &mut [f64],
        omega_rad_s: &mut [f64],
    ) -> fgil_core::Result<()> {
        let rows = theta_rad.len() / self.n.max(1);
        let r = Python::attach(|py| -> PyResult<()> {
            let out = self.callback.call1(py, (k0,))?;
            let (t, w): (Bound<'_, PyAny>, Bound<'_, PyAny>) = out.bind(py).extract()?;
            for (what, src, dst) in [
                ("theta", &t, &mut *theta_rad),
                ("omega", &w, &mut *omega_rad_s),
            ] {
                let a = crate::arrays::read_f64(src, what)?;
                if a.shape != [rows, self.n] {
                    return Err(err(
                        Kind::Shape,
                        format!(
                            "upper layer {what}: expected shape ({rows}, {}), got {}",
                            self.n,
                            crate::arrays::shape_str(&a.shape)
                        ),
                    ));
                }
                if let Some(i) = a.values.iter().position(|v| !v.is_finite()) {
                    return Err(err(
                        Kind::NonFinite,
                        format!("upper layer {what}: non-finite value at flat index {i}"),
                    ));
                }
                dst.copy_from_slice(&a.values);
            }
            Ok(())
        });
        r.map_err(|e| {
            self.error = Some(e);
            fgil_core::CoreError::InvalidParameter {
                block: "UpperLayer",
                name: "python callback",
                value: k0 as f64,
                why: "raised (re-raised after the run)",
            }
        })
    }
}

/// One autonomous run (model = None: playback) into `out_dir` with `settings` (None: the
/// default, the fgil preset); returns what it wrote.
#[pyfunction]
#[pyo3(signature = (upper, height_m, out_dir, *, model=None, settings=None, seed=0, log_timing=true, upper_layer=None, robot=None))]
#[allow(clippy::too_many_arguments)]
pub fn run(
    py: Python<'_>,
    upper: PathBuf,
    height_m: f64,
    out_dir: PathBuf,
    model: Option<PathBuf>,
    settings: Option<RunSettings>,
    seed: u64,
    log_timing: bool,
    upper_layer: Option<Py<PyAny>>,
    robot: Option<PyRef<'_, RobotProfile>>,
) -> PyResult<results::RunOutput> {
    use fgil_study::runs::{DriverSpec, RunRequest};
    let profile = profile_of(robot.as_deref());
    let n_axes = profile.n_axes();
    let req = RunRequest {
        profile,
        upper,
        height_m,
        driver: match model {
            None => DriverSpec::Playback,
            Some(model) => DriverSpec::Network { model },
        },
        settings: or_default(settings),
        weights: Default::default(),
        seed,
        out_dir,
        log_timing,
    };
    let mut custom = upper_layer.map(|callback| PyUpper {
        callback,
        n: n_axes,
        error: None,
    });
    let out = interruptible(py, |stop| {
        let u = custom
            .as_mut()
            .map(|c| c as &mut dyn fgil_core::runtime::UpperLayer);
        fgil_study::runs::run(&req, u, stop)
    })?;
    if let Some(e) = custom.and_then(|c| c.error) {
        return Err(e);
    }
    Ok(out.mirror())
}

/// One evaluation rollout: a record, a board height, a seed and the run's settings.
#[pyclass(module = "fgil._fgil", frozen, from_py_object)]
#[derive(Clone)]
pub struct Rollout {
    inner: fgil_study::evaluate::Rollout,
}

#[pymethods]
impl Rollout {
    #[new]
    #[pyo3(signature = (upper, *, height_m, seed=0, settings=None))]
    fn new(upper: PathBuf, height_m: f64, seed: u64, settings: Option<RunSettings>) -> Self {
        let inner = fgil_study::evaluate::Rollout {
            upper,
            height_m,
            seed,
            settings: or_default(settings),
        };
        Self { inner }
    }
}

/// Evaluation rollouts of `model` (no files), `batch` at a time in lockstep sharing one
/// network forward, on `threads` threads; their scores in order. A rollout that fails
/// raises, naming it, after all have run.
#[pyfunction]
#[pyo3(signature = (model, rollouts, *, batch=32, threads=1, f16=false, robot=None))]
pub fn run_batch(
    py: Python<'_>,
    model: PathBuf,
    rollouts: Vec<Rollout>,
    batch: usize,
    threads: usize,
    f16: bool,
    robot: Option<PyRef<'_, RobotProfile>>,
) -> PyResult<Vec<results::RunSummary>> {
    use fgil_study::evaluate::{evaluate, BatchOptions};
    let rollouts: Vec<_> = rollouts.into_iter().map(|r| r.inner).collect();
    let weights = match f16 {
        true => fgil_core::nn::WeightPrecision::F16,
        false => fgil_core::nn::WeightPrecision::F32,
    };
    let options = BatchOptions {
        batch,
        threads,
        weights,
    };
    let profile = profile_of(robot.as_deref());
    let scored = interruptible(py, |stop| {
        evaluate((&profile, &model), &rollouts, options, stop)
    })?;
    scored
        .into_iter()
        .enumerate()
        .map(|(i, r)| {
            r.map(Mirror::mirror)
                .map_err(|e| naming_rollout(py, i, e.to_py()))
        })
        .collect()
}

/// `e`, of the same class, its message prefixed with the rollout that raised it.
fn naming_rollout(py: Python<'_>, i: usize, e: PyErr) -> PyErr {
    PyErr::from_type(e.get_type(py), format!("rollout {i}: {}", e.value(py)))
}

/// The paper's experiments (`which`: gains, compare, generalize, all); returns the rows.
#[pyfunction]
#[pyo3(signature = (which, out, mlp, lstm, runs=5, jobs=None, robot=None, preset="fgil"))]
#[allow(clippy::too_many_arguments)] // one per keyword argument of the Python function
pub fn experiment(
    py: Python<'_>,
    which: &str,
    out: PathBuf,
    mlp: PathBuf,
    lstm: PathBuf,
    runs: u64,
    jobs: Option<usize>,
    robot: Option<PyRef<'_, RobotProfile>>,
    preset: &str,
) -> PyResult<Vec<results::ResultRow>> {
    use fgil_study::experiment::{run_study, StudyConfig, Which};
    let which = match which {
        "gains" => vec![Which::Gains],
        "compare" => vec![Which::Compare],
        "generalize" => vec![Which::Generalize],
        "all" => vec![Which::Gains, Which::Compare, Which::Generalize],
        other => {
            return Err(err(
                Kind::Parameter,
                format!("experiment {other:?}: expected gains, compare, generalize or all"),
            ))
        }
    };
    let threads = fgil_study::pool::threads_or_cores(jobs);
    let cfg = StudyConfig {
        profile: profile_of(robot.as_deref()),
        out,
        mlp,
        lstm,
        runs,
        threads,
        weights: fgil_core::nn::WeightPrecision::F32,
        settings: fgil_core::session::RunSettings::preset(preset).ok_or_else(|| {
            err(
                Kind::Parameter,
                format!("preset {preset:?}: expected 'fgil' or 'paper'"),
            )
        })?,
    };
    let rows = interruptible(py, |stop| run_study(&cfg, &which, stop))?;
    Ok(rows.mirror())
}

/// Adds the simulator's functions and result classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    results::register(m)?;
    m.add("DEFAULT_CHAR_HEIGHT_M", fgil_font::DEFAULT_CHAR_HEIGHT_M)?;
    m.add_function(wrap_pyfunction!(collect, m)?)?;
    m.add_function(wrap_pyfunction!(teach, m)?)?;
    m.add_function(wrap_pyfunction!(render, m)?)?;
    m.add_function(wrap_pyfunction!(compare_ink, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(run_batch, m)?)?;
    m.add_class::<Rollout>()?;
    m.add_function(wrap_pyfunction!(experiment, m)?)?;
    m.add_function(wrap_pyfunction!(cli::run_cli, m)?)?;
    Ok(())
}
