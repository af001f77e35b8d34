//! The analysis functions: `ultimate_bound` (report 4.5 / 6.6) and its `BoundResult`,
//! and `observability_rank`. Long ones run interruptibly ([`crate::interrupt`]).

use crate::convert::{arg, finite, mat_to_py, positive, slice_to_py, vector};
use crate::errors::{ctrl_error, factory_error, value_error, IntoPyResult};
use crate::interrupt::interruptible;
use crate::params::PyParams;
use crate::sim::options_from_dict;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quad_ctrl::estimation::{self, MeasurementSet};
use quad_ctrl::factory::FactoryError;
use quad_ctrl::sim::DIVERGENCE_RADIUS;
use quad_ctrl::studies::bound::{ultimate_bound_with, BoundSettings};
use quad_ctrl::CtrlError;
use quad_dyn::Quadrotor;

/// Rank of the observability matrix of the 15-state augmented model (12 states + wind
/// force) linearized at hover, for the measurement set "report" (eq. 6.16: velocities
/// and Euler rates) or "full" (every state). 15 = fully observable.
#[pyfunction]
#[pyo3(signature = (measurement, params=None))]
pub fn observability_rank(
    measurement: &str,
    params: Option<PyRef<'_, PyParams>>,
) -> PyResult<usize> {
    let m = Quadrotor::new(PyParams::or_default(params)).py()?;
    let set = MeasurementSet::from_name(measurement).map_err(|_| {
        value_error(format!(
            "unknown measurement '{measurement}': expected 'report' or 'full'"
        ))
    })?;
    Ok(estimation::observability_rank(&m, set))
}

/// Result of `quadrs.ultimate_bound`: one entry per sigma.
#[pyclass(name = "BoundResult", module = "quadrs._quadrs", frozen)]
pub struct PyBoundResult {
    /// Noise standard deviations (N), (k,).
    #[pyo3(get)]
    sigma: Py<PyArray1<f64>>,
    /// Supremum of V = e^T P e after the transient (the report's ultimate bound), (k,).
    #[pyo3(get)]
    bound: Py<PyArray1<f64>>,
    /// Mean of V after the transient, (k,).
    #[pyo3(get)]
    mean_v: Py<PyArray1<f64>>,
    /// Linear-theory prediction trace(P S) of the mean, (k,).
    #[pyo3(get)]
    predicted: Py<PyArray1<f64>>,
    /// Lyapunov matrix P (12, 12) of the sampled closed loop with Q = I.
    #[pyo3(get)]
    p: Py<PyArray2<f64>>,
    /// Sampled closed-loop state matrix A_cl (12, 12).
    #[pyo3(get)]
    a_cl: Py<PyArray2<f64>>,
    /// Controller name.
    #[pyo3(get)]
    controller: String,
}

/// Ultimate-bound sweep (report 4.5 / 6.6): hover under white force noise of each
/// sigma (N); V(e) = e^T P e with P from the closed-loop Lyapunov equation (Q = I).
/// Every other keyword is a controller option, as in `simulate` (`horizon`,
/// `state_constraints`, `fast_path` for the MPC, `measurement` for ANDI, ...). Runs on a
/// worker thread with the GIL released; Ctrl-C stops it.
#[pyfunction]
#[pyo3(signature = (controller, sigmas, duration=60.0, seed=0, hover=None, settle=5.0, **options))]
#[allow(clippy::too_many_arguments)]
pub fn ultimate_bound(
    py: Python<'_>,
    controller: &str,
    #[pyo3(from_py_with = arg::sigmas)] sigmas: Vec<f64>,
    #[pyo3(from_py_with = arg::duration)] duration: f64,
    #[pyo3(from_py_with = arg::seed)] seed: i128,
    hover: Option<&Bound<'_, PyAny>>,
    #[pyo3(from_py_with = arg::settle)] settle: f64,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyBoundResult> {
    let mut s = BoundSettings {
        duration: positive("duration", duration)?,
        settle: finite("settle", settle)?,
        seed: u64::try_from(seed).map_err(|_| {
            value_error(format!(
                "`seed` must be an integer in [0, 2^64), got {seed}"
            ))
        })?,
        options: options_from_dict(options)?,
        ..Default::default()
    };
    if let Some(h) = hover.filter(|h| !h.is_none()) {
        s.hover = vector::<3>("hover", h)?;
        if s.hover.norm() > DIVERGENCE_RADIUS {
            return Err(value_error(format!(
                "`hover` must be within {DIVERGENCE_RADIUS} m of the origin (the divergence \
                 radius of a run), got {:?}",
                s.hover.as_slice()
            )));
        }
    }
    if !sigmas.iter().all(|v| v.is_finite() && *v >= 0.0) || sigmas.is_empty() {
        return Err(value_error(
            "`sigmas` must be a non-empty sequence of finite values >= 0 (N)",
        ));
    }
    let name = controller.to_string();
    let work_name = name.clone();
    let r = interruptible(py, move |cancel| {
        ultimate_bound_with(&work_name, &sigmas, &s, cancel)
    })?
    .map_err(|e| match e {
        FactoryError::Ctrl(CtrlError::InvalidSetting {
            name: "controller",
            reason,
        }) => value_error(format!("controller '{name}': {reason}")),
        FactoryError::Ctrl(other) => ctrl_error(other),
        other => factory_error(other),
    })?;
    Ok(PyBoundResult {
        sigma: slice_to_py(py, &r.sigma).unbind(),
        bound: slice_to_py(py, &r.bound).unbind(),
        mean_v: slice_to_py(py, &r.mean_v).unbind(),
        predicted: slice_to_py(py, &r.predicted).unbind(),
        p: mat_to_py(py, &r.p).unbind(),
        a_cl: mat_to_py(py, &r.a_cl).unbind(),
        controller: controller.to_string(),
    })
}
