//! The analysis functions: `ultimate_bound` (report 4.5 / 6.6) and its `BoundResult`,
//! and `observability_rank`. Long ones run interruptibly ([`crate::interrupt`]).

use crate::convert::{arg, finite, mat_to_py, positive, slice_to_py, vector};
use crate::errors::{
    ctrl_error, factory_error, internal_error, size_error, value_error, IntoPyResult,
};
use crate::interrupt::interruptible;
use crate::params::PyParams;
use crate::pickle;
use crate::sim::{
    batch_size_py, client_arg, options_from_dict, sweep_module, with_progress, workers_arg,
    workers_py, MAX_SWEEP_BYTES,
};
use nalgebra::SMatrix;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple, PyType};
use quad_ctrl::estimation::{self, MeasurementSet};
use quad_ctrl::factory::FactoryError;
use quad_ctrl::sim::log::{SimLog, MAX_LOG_BYTES};
use quad_ctrl::sim::DIVERGENCE_RADIUS;
use quad_ctrl::studies::bound::{check, ultimate_bound_par, BoundResult, BoundSettings};
use quad_ctrl::CtrlError;
use quad_dyn::{Quadrotor, NX};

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
    inner: BoundResult,
}

impl PyBoundResult {
    /// Wrap a Rust result.
    pub fn new(py: Python<'_>, controller: &str, r: BoundResult) -> Self {
        Self {
            sigma: slice_to_py(py, &r.sigma).unbind(),
            bound: slice_to_py(py, &r.bound).unbind(),
            mean_v: slice_to_py(py, &r.mean_v).unbind(),
            predicted: slice_to_py(py, &r.predicted).unbind(),
            p: mat_to_py(py, &r.p).unbind(),
            a_cl: mat_to_py(py, &r.a_cl).unbind(),
            controller: controller.to_string(),
            inner: r,
        }
    }

    /// The Rust result.
    pub fn inner(&self) -> &BoundResult {
        &self.inner
    }
}

/// A (12, 12) float64 array of a state, every bit kept.
fn square(what: &str, v: &Bound<'_, PyAny>) -> PyResult<SMatrix<f64, NX, NX>> {
    let rows = pickle::f64_rows::<NX>("BoundResult", what, v)?;
    if rows.len() != NX {
        return Err(pickle::bad_state(
            "BoundResult",
            format!("`{what}` has {} rows, expected {NX}", rows.len()),
        ));
    }
    Ok(SMatrix::<f64, NX, NX>::from_fn(|i, j| rows[i][j]))
}

#[pymethods]
impl PyBoundResult {
    /// Pickle support ([`crate::pickle`]): the arrays as they are.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let me = slf.get();
        let state = (
            pickle::FORMAT,
            &me.controller,
            me.sigma.bind(py),
            me.bound.bind(py),
            me.mean_v.bind(py),
            me.predicted.bind(py),
            me.p.bind(py),
            me.a_cl.bind(py),
        )
            .into_pyobject(py)?;
        pickle::reduce(slf.as_any(), state)
    }

    /// Rebuild a result from the state of `__reduce__` (used by pickle).
    #[classmethod]
    fn _from_state(
        _cls: &Bound<'_, PyType>,
        py: Python<'_>,
        state: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        const C: &str = "BoundResult";
        let p = pickle::parts(C, state, 7)?;
        let controller: String = pickle::get(C, "controller", &p[0])?;
        let r = BoundResult {
            sigma: pickle::f64s(C, "sigma", &p[1])?,
            bound: pickle::f64s(C, "bound", &p[2])?,
            mean_v: pickle::f64s(C, "mean_v", &p[3])?,
            predicted: pickle::f64s(C, "predicted", &p[4])?,
            p: square("p", &p[5])?,
            a_cl: square("a_cl", &p[6])?,
        };
        pickle::same_length(
            C,
            r.sigma.len(),
            &[
                ("bound", r.bound.len()),
                ("mean_v", r.mean_v.len()),
                ("predicted", r.predicted.len()),
            ],
        )?;
        Ok(Self::new(py, &controller, r))
    }
}

/// Ultimate-bound sweep (report 4.5 / 6.6): hover under white force noise of each
/// sigma (N); V(e) = e^T P e with P from the closed-loop Lyapunov equation (Q = I).
/// Every other keyword is a controller option, as in `simulate` (`horizon`,
/// `state_constraints`, `fast_path` for the MPC, `measurement` for ANDI, ...). The sigmas
/// run on `workers` threads (default: one per core) with the GIL released, or with
/// `client` (a `dask.distributed.Client`) as tasks of `batch_size` sigmas; the result is
/// the same bit for bit. `progress`: a bar on stderr (None: when it is a terminal).
/// Ctrl-C stops it.
#[pyfunction]
#[pyo3(signature = (controller, sigmas, duration=60.0, seed=0, hover=None, settle=5.0, *,
    workers=None, client=None, progress=None, batch_size=None, **options))]
#[allow(clippy::too_many_arguments)]
pub fn ultimate_bound(
    py: Python<'_>,
    controller: &str,
    #[pyo3(from_py_with = arg::sigmas)] sigmas: Vec<f64>,
    #[pyo3(from_py_with = arg::duration)] duration: f64,
    #[pyo3(from_py_with = arg::seed)] seed: i128,
    hover: Option<&Bound<'_, PyAny>>,
    #[pyo3(from_py_with = arg::settle)] settle: f64,
    #[pyo3(from_py_with = workers_py)] workers: Option<i64>,
    client: Option<&Bound<'_, PyAny>>,
    progress: Option<bool>,
    #[pyo3(from_py_with = batch_size_py)] batch_size: Option<usize>,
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
    let workers = workers_arg(workers)?;
    let client = client_arg(client)?;
    if client.is_none() {
        check_parallel_logs(
            "`sigmas`",
            workers,
            sigmas.len(),
            1,
            bound_scenario_steps(s.duration),
        )?;
    }
    let name = controller.to_string();
    let map_err = |e| bound_error(&name, e);
    let r =
        match client {
            None => {
                let (work_name, work_s) = (name.clone(), s.clone());
                with_progress(
                    py,
                    progress,
                    sigmas.len(),
                    &format!("ultimate_bound {name}"),
                    move |cancel, done| {
                        ultimate_bound_par(&work_name, &sigmas, &work_s, workers, cancel, done)
                    },
                )?
                .map_err(map_err)?
            }
            Some(client) => {
                let (work_name, work_s) = (name.clone(), s.clone());
                interruptible(py, move |_| check(&work_name, &work_s))?.map_err(map_err)?;
                let kwargs = match options {
                    Some(o) => o.copy()?,
                    None => PyDict::new(py),
                };
                kwargs.set_item("duration", s.duration)?;
                kwargs.set_item("seed", s.seed)?;
                kwargs.set_item("hover", s.hover.as_slice().to_vec())?;
                kwargs.set_item("settle", s.settle)?;
                kwargs.set_item("workers", workers)?;
                let parts = sweep_module(py)?.call_method1(
                    "bound_on",
                    (client, &name, sigmas.clone(), kwargs, progress, batch_size),
                )?;
                let mut merged: Option<BoundResult> = None;
                for part in parts.try_iter()? {
                    let part = part?;
                    let part = part.cast::<PyBoundResult>()?.get().inner.clone();
                    match &mut merged {
                        None => merged = Some(part),
                        Some(m) => {
                            m.sigma.extend(part.sigma);
                            m.bound.extend(part.bound);
                            m.mean_v.extend(part.mean_v);
                            m.predicted.extend(part.predicted);
                        }
                    }
                }
                match merged {
                    Some(m) if m.sigma == sigmas => m,
                    _ => return Err(internal_error(
                        "internal error in quadrs: the cluster's batches do not cover the sigmas",
                    )),
                }
            }
        };
    Ok(PyBoundResult::new(py, controller, r))
}

/// Control steps of one run of the bound sweep lasting `duration` s (S1's 50 Hz).
fn bound_scenario_steps(duration: f64) -> u128 {
    let sc = quad_ctrl::sim::Scenario {
        duration,
        ..quad_ctrl::sim::Scenario::s1()
    };
    sc.control_steps() as u128
}

/// The logs alive at once in a parallel sweep (one per thread, `runs_per_item` runs of
/// `steps` control steps each) must fit in [`MAX_SWEEP_BYTES`]; `what` names the sweep's
/// items.
pub fn check_parallel_logs(
    what: &str,
    workers: Option<usize>,
    items: usize,
    runs_per_item: u128,
    steps: u128,
) -> PyResult<()> {
    if SimLog::bytes_for(steps) > MAX_LOG_BYTES {
        return Ok(()); // one run over its own limit: refused naming `duration`, as before
    }
    let threads = workers
        .unwrap_or_else(rayon::current_num_threads)
        .min(items) as u128;
    let bytes = threads
        .saturating_mul(runs_per_item)
        .saturating_mul(SimLog::bytes_for(steps));
    if bytes > MAX_SWEEP_BYTES {
        return Err(size_error(format!(
            "{what} on {threads} threads at once: {threads} x {runs_per_item} logs of {steps} \
             steps would need {bytes} bytes, over the limit of {MAX_SWEEP_BYTES} bytes per \
             call; use fewer workers or a shorter duration"
        )));
    }
    Ok(())
}

/// The error of a sweep, with the controller's name where it is the setting at fault.
fn bound_error(name: &str, e: FactoryError) -> PyErr {
    match e {
        FactoryError::Ctrl(CtrlError::InvalidSetting {
            name: "controller",
            reason,
        }) => value_error(format!("controller '{name}': {reason}")),
        FactoryError::Ctrl(other) => ctrl_error(other),
        other => factory_error(other),
    }
}
