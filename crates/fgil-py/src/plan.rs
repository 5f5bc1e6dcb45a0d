//! `solve_box_qp` (always) and `plan_text` (with the simulator, feature `sim`): the planner's
//! QP and the planned upper layer.

use crate::arrays::{read_f64, shape_str};
use crate::errors::{core_err, err, Kind};
use crate::profile::{profile_of, RobotProfile};
use numpy::PyArray1;
use pyo3::prelude::*;
#[cfg(feature = "sim")]
use std::path::PathBuf;

/// `argmin ½xᵀPx + cᵀx` subject to `lo ≤ x ≤ hi` (`P` (n, n) symmetric positive semidefinite;
/// its upper triangle is read): the QP of the planner's inverse kinematics, solved in Rust.
#[pyfunction]
#[pyo3(signature = (p, c, lo, hi))]
pub fn solve_box_qp<'py>(
    py: Python<'py>,
    p: &Bound<'py, PyAny>,
    c: &Bound<'py, PyAny>,
    lo: &Bound<'py, PyAny>,
    hi: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let p = read_f64(p, "p")?;
    let vec = |v: &Bound<'py, PyAny>, what: &str| -> PyResult<Vec<f64>> {
        let a = read_f64(v, what)?;
        match a.shape[..] {
            [_] => Ok(a.values),
            _ => Err(err(
                Kind::Shape,
                format!("{what}: expected a vector, got {}", shape_str(&a.shape)),
            )),
        }
    };
    let (c, lo, hi) = (vec(c, "c")?, vec(lo, "lo")?, vec(hi, "hi")?);
    let n = c.len();
    if p.shape != [n, n] || lo.len() != n || hi.len() != n {
        return Err(err(
            Kind::Shape,
            format!(
                "expected p ({n}, {n}) and lo, hi ({n},) for c ({n},), got p {}, lo ({},), hi ({},)",
                shape_str(&p.shape),
                lo.len(),
                hi.len()
            ),
        ));
    }
    let p = nalgebra::DMatrix::from_row_slice(n, n, &p.values);
    let x = py
        .detach(|| fgil_core::robot::ik::solve_box_qp(&p, &c, &lo, &hi))
        .map_err(core_err)?;
    Ok(PyArray1::from_vec(py, x))
}

/// Plans `text` and writes it to `out` (`.mcap`), an upper-layer record `run` takes; returns
/// `(out, seconds of writing, ticks, largest IK error [m])`.
#[cfg(feature = "sim")]
#[pyfunction]
#[pyo3(signature = (text, height_m, out, char_height_m=fgil_font::DEFAULT_CHAR_HEIGHT_M, speed_m_s=None, free_spin=false, robot=None))]
#[allow(clippy::too_many_arguments)] // one per keyword argument of the Python function
pub fn plan_text(
    py: Python<'_>,
    text: &str,
    height_m: f64,
    out: PathBuf,
    char_height_m: f64,
    speed_m_s: Option<f64>,
    free_spin: bool,
    robot: Option<PyRef<'_, RobotProfile>>,
) -> PyResult<(PathBuf, f64, usize, f64)> {
    let mut params = fgil_plan::PlanParams::default();
    if let Some(v) = speed_m_s {
        if !(v.is_finite() && (0.005..=0.2).contains(&v)) {
            return Err(err(
                Kind::Parameter,
                format!("speed_m_s {v} is outside 0.005..0.2 m/s"),
            ));
        }
        params.speed_m_s = v;
    }
    if free_spin {
        params.spin = fgil_plan::Spin::Free;
    }
    let profile = profile_of(robot.as_deref());
    py.detach(|| {
        fgil_plan::check_plan_output(&out)?;
        let plan = fgil_plan::plan_text(&profile, text, char_height_m, height_m, &params)?;
        let path = fgil_plan::write_plan(&plan, &profile, &out)?;
        let secs = plan.path.points.len() as f64 * plan.path.dt_secs;
        Ok::<_, fgil_plan::error::PlanError>((
            path,
            secs,
            plan.path.points.len(),
            plan.joints.max_ik_error_m,
        ))
    })
    .map_err(crate::errors::ToPyErr::to_py)
}

/// Adds the planner's functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(solve_box_qp, m)?)?;
    #[cfg(feature = "sim")]
    m.add_function(wrap_pyfunction!(plan_text, m)?)?;
    Ok(())
}
