//! `load_trial`: one MCAP trial decoded in Rust into numpy arrays.

use crate::errors::{err, log_err, Kind};
use crate::profile::{profile_of, RobotProfile};
use fgil_log::read::{read_trial, ColumnKind, ReadOptions};
use numpy::{PyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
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

/// One signal of an arm per tick: angle, velocity, reaction torque, each `(T, n_axes)`.
type ArmArrays<'py> = (
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
);

/// `(T, n)` rows of `a` as one slice, refused unless that shape and finite.
fn rows<'a>(
    a: &'a PyReadonlyArray2<'_, f64>,
    what: &str,
    (t, n): (usize, usize),
) -> PyResult<&'a [f64]> {
    if a.shape() != [t, n] {
        return Err(err(
            Kind::Shape,
            format!("{what}: shape {:?}, expected ({t}, {n})", a.shape()),
        ));
    }
    let v = a
        .as_slice()
        .map_err(|_| err(Kind::Shape, format!("{what}: not a contiguous array")))?;
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(v),
        Some(i) => Err(err(
            Kind::NonFinite,
            format!("{what}: row {}, column {} is {}", i / n, i % n, v[i]),
        )),
    }
}

/// Writes a bilateral trial log at the control rate (2 ms ticks) from arrays, as
/// `fgil-sim collect` writes one: the follower's and the leader's joint states (angle,
/// velocity, reaction torque) on `/follower/joint_states` and `/leader/joint_states`, with
/// `metadata` (its `mode`, `axes` and `format` are set here) and the arm of `robot` for viewers
/// (None: the default arm; `axes` must be its axes). A new file only, written under a temporary
/// name, then renamed; every array is checked before anything is written.
#[pyfunction]
#[pyo3(signature = (path, axes, follower, leader, metadata, robot=None))]
pub fn write_trial(
    py: Python<'_>,
    path: PathBuf,
    axes: Vec<String>,
    follower: ArmArrays<'_>,
    leader: ArmArrays<'_>,
    mut metadata: BTreeMap<String, String>,
    robot: Option<PyRef<'_, RobotProfile>>,
) -> PyResult<()> {
    let profile = profile_of(robot.as_deref());
    let (t, n) = (follower.0.shape()[0], axes.len());
    if t == 0 || n == 0 {
        return Err(err(Kind::Shape, "write_trial: no ticks or no axes"));
    }
    if axes.iter().map(String::as_str).ne(profile.joint_names()) {
        let want = profile.joint_names();
        return Err(err(
            Kind::Parameter,
            format!(
                "write_trial: axes {axes:?} are not the arm {}'s {want:?}",
                profile.name
            ),
        ));
    }
    if path.exists() {
        return Err(err(
            Kind::Parameter,
            format!(
                "{}: exists (write_trial never replaces a file)",
                path.display()
            ),
        ));
    }
    if let Some(dir) = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty() && !d.is_dir())
    {
        return Err(err(
            Kind::Parameter,
            format!(
                "{}: its folder {} does not exist",
                path.display(),
                dir.display()
            ),
        ));
    }
    let names: Vec<&str> = axes.iter().map(String::as_str).collect();
    let f = [
        ("follower theta", &follower.0),
        ("follower omega", &follower.1),
        ("follower tau", &follower.2),
    ];
    let l = [
        ("leader theta", &leader.0),
        ("leader omega", &leader.1),
        ("leader tau", &leader.2),
    ];
    let mut arms = Vec::with_capacity(6);
    for (what, a) in f.iter().chain(&l) {
        arms.push(rows(a, what, (t, n))?);
    }
    metadata.insert("format".into(), "fgil-log/1".into());
    metadata.insert("mode".into(), "bilateral".into());
    metadata.insert("axes".into(), axes.join(","));
    py.detach(|| write_rows((&path, &profile), &names, &arms, &metadata))
        .map_err(log_err)
}

fn write_rows(
    (path, profile): (&std::path::Path, &fgil_core::robot::Profile),
    names: &[&str],
    arms: &[&[f64]],
    metadata: &BTreeMap<String, String>,
) -> fgil_log::LogResult<()> {
    use fgil_log::Topic;
    fgil_log::staged::check_destination(path, "mcap", &[])?;
    let staged = fgil_log::staged::Staged::new(path);
    let mut log = fgil_log::TrialLog::create(staged.path(), metadata)?;
    log.show_arm(profile)?;
    let n = names.len();
    let dt_ns = (fgil_core::schedule::CONTROL_PERIOD_SECS * 1e9).round() as u64;
    let topics = [Topic::FollowerJoints, Topic::LeaderJoints];
    for k in 0..arms[0].len() / n {
        let row = k * n..(k + 1) * n;
        for (side, topic) in topics.iter().enumerate() {
            let [th, om, ta] = [0, 1, 2].map(|j| &arms[3 * side + j][row.clone()]);
            log.joints(*topic, k as u64 * dt_ns, names, th, om, ta)?;
        }
        log.maybe_flush(k as u64 * dt_ns)?;
    }
    log.finish()?;
    staged.commit()?;
    Ok(())
}
