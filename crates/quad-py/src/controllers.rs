//! Controller and estimator objects usable step by step from Python (issue 4 / 6):
//! `Lqr`, `Ndi`, `Andi`, `Mpc`, `WindUkf`, and `observability_rank`.
//!
//! Each class wraps the Rust type; its settings come from the same option parsing
//! as `simulate` ([`crate::factory`]), so a keyword means the same thing in both.

use crate::convert::{finite, mat_to_py, positive, vec_to_py, vector};
use crate::errors::{value_error, IntoPyResult};
use crate::factory::{mpc_settings, ndi_settings, Options};
use crate::params::PyParams;
use crate::sim::{options_from_dict, reference_arg};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quad_ctrl::andi::{Andi, AndiSettings};
use quad_ctrl::estimation::{self, MeasurementSet, WindUkf, WindUkfSettings};
use quad_ctrl::fastpath::{DeclineReason, FastOutcome};
use quad_ctrl::lqr::{Lqr, LqrSettings};
use quad_ctrl::mpc::Mpc;
use quad_ctrl::ndi::Ndi;
use quad_ctrl::{Controller, Observation};
use quad_dyn::{AnyReference, Input, Quadrotor, RotorLimits, State, NU, NX};

fn model(params: Option<PyRef<'_, PyParams>>) -> PyResult<Quadrotor> {
    Quadrotor::new(PyParams::or_default(params)).py()
}

fn parse_reference(v: Option<&Bound<'_, PyAny>>) -> PyResult<AnyReference> {
    match v {
        Some(v) if !v.is_none() => reference_arg(v),
        _ => Ok(AnyReference::default()),
    }
}

fn finish(o: Options, name: &str) -> PyResult<()> {
    o.finish(name).py()
}

fn time(t: f64) -> PyResult<f64> {
    finite("t", t)
}

fn input_or_hover(m: &Quadrotor, u: Option<&Bound<'_, PyAny>>) -> PyResult<Input> {
    match u {
        Some(u) if !u.is_none() => vector::<NU>("last_input", u),
        _ => Ok(m.hover_input()),
    }
}

/// Discrete LQR with saturation on the hover model (report weights by default).
#[pyclass(name = "Lqr", module = "quadrs._quadrs")]
pub struct PyLqr {
    inner: Lqr,
    model: Quadrotor,
}

#[pymethods]
impl PyLqr {
    #[new]
    #[pyo3(
        signature = (dt=0.02, reference=None, params=None, q=None, r=None),
        text_signature = "(dt=0.02, reference='figure8', params=None, q=None, r=None)"
    )]
    fn new(
        dt: f64,
        reference: Option<&Bound<'_, PyAny>>,
        params: Option<PyRef<'_, PyParams>>,
        q: Option<&Bound<'_, PyAny>>,
        r: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let m = model(params)?;
        let mut s = LqrSettings {
            dt: positive("dt", dt)?,
            ..LqrSettings::default()
        };
        if let Some(q) = q.filter(|q| !q.is_none()) {
            s.q = vector::<NX>("q", q)?.into();
        }
        if let Some(r) = r.filter(|r| !r.is_none()) {
            s.r = vector::<NU>("r", r)?.into();
        }
        Ok(Self {
            inner: Lqr::new(m, parse_reference(reference)?, s).py()?,
            model: m,
        })
    }

    /// Rotor thrusts (4,) N for the true state `x` (12,) at time `t` (s).
    fn control<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        t: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x: State = vector::<NX>("x", x)?;
        let obs = Observation::perfect(x, self.model.hover_input());
        let u = self.inner.step(time(t)?, &obs).py()?;
        Ok(vec_to_py(py, &u))
    }

    /// Feedback gain K (4, 12): u = u_hover - K (x - x_ref).
    #[getter]
    fn gain<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        mat_to_py(py, self.inner.gain())
    }

    /// DARE solution P (12, 12).
    #[getter]
    fn cost_to_go<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        mat_to_py(py, self.inner.cost_to_go())
    }

    /// Forget internal state.
    fn reset(&mut self) {
        self.inner.reset();
    }
}

/// Nonlinear dynamic inversion (report ch. 5) on the true state.
#[pyclass(name = "Ndi", module = "quadrs._quadrs")]
pub struct PyNdi {
    inner: Ndi,
    model: Quadrotor,
}

#[pymethods]
impl PyNdi {
    #[new]
    #[pyo3(
        signature = (dt=0.02, reference=None, params=None, **gains),
        text_signature = "(dt=0.02, reference='figure8', params=None, **gains)"
    )]
    fn new(
        dt: f64,
        reference: Option<&Bound<'_, PyAny>>,
        params: Option<PyRef<'_, PyParams>>,
        gains: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let m = model(params)?;
        let mut o = options_from_dict(gains)?;
        let s = ndi_settings(&mut o, positive("dt", dt)?, RotorLimits::default()).py()?;
        finish(o, "ndi")?;
        Ok(Self {
            inner: Ndi::new(m, parse_reference(reference)?, s).py()?,
            model: m,
        })
    }

    /// Rotor thrusts (4,) N for the true state `x` (12,) at time `t` (s).
    fn control<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        t: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x: State = vector::<NX>("x", x)?;
        let obs = Observation::perfect(x, self.model.hover_input());
        let u = self.inner.step(time(t)?, &obs).py()?;
        Ok(vec_to_py(py, &u))
    }

    /// Forget the integrators.
    fn reset(&mut self) {
        self.inner.reset();
    }
}

/// Adaptive NDI (report ch. 6.3): NDI on the wind UKF's estimates, wind compensated.
#[pyclass(name = "Andi", module = "quadrs._quadrs")]
pub struct PyAndi {
    inner: Andi,
    model: Quadrotor,
}

#[pymethods]
impl PyAndi {
    #[new]
    #[pyo3(
        signature = (dt=0.02, reference=None, params=None, measurement="full", wind_compensation=true, **gains),
        text_signature = "(dt=0.02, reference='figure8', params=None, measurement='full', wind_compensation=True, **gains)"
    )]
    fn new(
        dt: f64,
        reference: Option<&Bound<'_, PyAny>>,
        params: Option<PyRef<'_, PyParams>>,
        measurement: &str,
        wind_compensation: bool,
        gains: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let m = model(params)?;
        let dt = positive("dt", dt)?;
        let mut o = options_from_dict(gains)?;
        let mut s = AndiSettings {
            ndi: ndi_settings(&mut o, dt, RotorLimits::default()).py()?,
            wind_compensation,
            ..AndiSettings::default()
        };
        finish(o, "andi")?;
        s.ukf.dt = dt;
        s.ukf.measurement = MeasurementSet::from_name(measurement).py()?;
        Ok(Self {
            inner: Andi::new(m, parse_reference(reference)?, s).py()?,
            model: m,
        })
    }

    /// Rotor thrusts (4,) N from the measurement `y` (12,: every state component, noisy;
    /// the filter uses the components of its measurement set), the thrusts applied over
    /// the last period `last_input` (4,) N (hover if None), at time `t` (s).
    #[pyo3(signature = (y, t, last_input=None))]
    fn control<'py>(
        &mut self,
        py: Python<'py>,
        y: &Bound<'py, PyAny>,
        t: f64,
        last_input: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let y: State = vector::<NX>("y", y)?;
        let u_last = input_or_hover(&self.model, last_input)?;
        let obs = Observation {
            state: y,
            measurement: y,
            last_input: u_last,
        };
        let u = self.inner.step(time(t)?, &obs).py()?;
        Ok(vec_to_py(py, &u))
    }

    /// Estimated wind force (3,) N.
    #[getter]
    fn wind_estimate<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_to_py(py, &self.inner.filter().wind())
    }

    /// Estimated state (12,).
    #[getter]
    fn state_estimate<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_to_py(py, &self.inner.filter().state())
    }

    /// Forget the filter and the integrators.
    fn reset(&mut self) {
        self.inner.reset();
    }
}

/// Constrained linear MPC on Clarabel (report ch. 4), QP built once.
#[pyclass(name = "Mpc", module = "quadrs._quadrs")]
pub struct PyMpc {
    inner: Mpc,
}

#[pymethods]
impl PyMpc {
    #[new]
    #[pyo3(
        signature = (horizon=50, dt=0.02, state_constraints=true, reference=None, params=None, **options),
        text_signature = "(horizon=50, dt=0.02, state_constraints=True, reference='figure8', params=None, **options)"
    )]
    fn new(
        horizon: i64,
        dt: f64,
        state_constraints: bool,
        reference: Option<&Bound<'_, PyAny>>,
        params: Option<PyRef<'_, PyParams>>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let m = model(params)?;
        let horizon = usize::try_from(horizon)
            .map_err(|_| value_error(format!("`horizon` must be >= 1, got {horizon}")))?;
        let mut o = options_from_dict(options)?;
        let mut s = mpc_settings(&mut o, positive("dt", dt)?, RotorLimits::default()).py()?;
        finish(o, "mpc")?;
        s.horizon = horizon;
        s.state_constraints = state_constraints;
        Ok(Self {
            inner: Mpc::new(m, parse_reference(reference)?, s).py()?,
        })
    }

    /// Rotor thrusts (4,) N for the true state `x` (12,) at time `t` (s). GIL released
    /// while the QP is solved.
    fn control<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        t: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x: State = vector::<NX>("x", x)?;
        let t = time(t)?;
        let inner = &mut self.inner;
        let u = py.detach(|| inner.control(t, &x)).py()?;
        Ok(vec_to_py(py, &u))
    }

    /// Wall time of the last QP solve (s).
    #[getter]
    fn last_solve_time(&self) -> f64 {
        self.inner.last_solve_time()
    }

    /// What the last step applied: "not_run", "solved", "fallback_shifted", "fallback_lqr".
    #[getter]
    fn last_status(&self) -> &'static str {
        self.inner.last_status().as_str()
    }

    /// Step counters: solved, fallback_shifted, fallback_lqr and failed solves by cause.
    #[getter]
    fn status_counts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.inner.status_counts();
        count_dict(
            py,
            &[
                ("solved", c.solved),
                ("fallback_shifted", c.fallback_shifted),
                ("fallback_lqr", c.fallback_lqr),
                ("max_iterations", c.max_iterations),
                ("time_limit", c.time_limit),
                ("infeasible", c.infeasible),
                ("almost_solved", c.almost_solved),
                ("numerical", c.numerical),
            ],
        )
    }

    /// Which path answered each step: "unconstrained" and "active_set" (the certified
    /// fast path) and "clarabel" (the interior-point solver behind it); these three add
    /// up to the steps taken. "active_set_from_admm" counts the "active_set" steps whose
    /// guess came from the ADMM predictor (cold starts).
    #[getter]
    fn path_counts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.inner.path_counts();
        count_dict(
            py,
            &[
                ("unconstrained", c.unconstrained),
                ("active_set", c.active_set),
                ("clarabel", c.clarabel),
                ("active_set_from_admm", c.admm),
            ],
        )
    }

    /// Which path answered the last step: "none", "unconstrained", "active_set", "clarabel".
    #[getter]
    fn last_path(&self) -> &'static str {
        self.inner.last_path().as_str()
    }

    /// What the fast path answered at the last step, or None (no step yet, or the fast
    /// path is off): {"outcome": "unconstrained"}, {"outcome": "active_set",
    /// "corrections": int, "active": int, "admm_iterations": int} (admm_iterations > 0
    /// when the guess came from the ADMM predictor), or {"outcome": "declined",
    /// "reason": "too_many_active" | "no_certificate" | "degenerate" | "non_finite"}.
    #[getter]
    fn last_fast_outcome<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(out) = self.inner.last_fast_outcome() else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        match out {
            FastOutcome::Unconstrained => d.set_item("outcome", "unconstrained")?,
            FastOutcome::ActiveSet {
                corrections,
                active,
                admm_iterations,
            } => {
                d.set_item("outcome", "active_set")?;
                d.set_item("corrections", corrections)?;
                d.set_item("active", active)?;
                d.set_item("admm_iterations", admm_iterations)?;
            }
            FastOutcome::Declined(reason) => {
                d.set_item("outcome", "declined")?;
                d.set_item(
                    "reason",
                    match reason {
                        DeclineReason::TooManyActive => "too_many_active",
                        DeclineReason::NoCertificate => "no_certificate",
                        DeclineReason::Degenerate => "degenerate",
                        DeclineReason::NonFinite => "non_finite",
                    },
                )?;
            }
        }
        Ok(Some(d))
    }

    /// Prediction horizon (steps).
    #[getter]
    fn horizon(&self) -> usize {
        self.inner.settings().horizon
    }

    /// Forget the plan and the counters.
    fn reset(&mut self) {
        self.inner.reset();
    }
}

/// The 15-state wind UKF (report eq. 6.17): quadrotor state plus wind force.
#[pyclass(name = "WindUkf", module = "quadrs._quadrs")]
pub struct PyWindUkf {
    inner: WindUkf,
}

#[pymethods]
impl PyWindUkf {
    #[new]
    #[pyo3(signature = (dt=0.02, measurement="full", params=None, x0=None))]
    fn new(
        dt: f64,
        measurement: &str,
        params: Option<PyRef<'_, PyParams>>,
        x0: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let m = model(params)?;
        let x0 = match x0 {
            Some(v) if !v.is_none() => vector::<NX>("x0", v)?,
            _ => State::zeros(),
        };
        let s = WindUkfSettings {
            dt: positive("dt", dt)?,
            measurement: MeasurementSet::from_name(measurement).py()?,
            ..WindUkfSettings::default()
        };
        Ok(Self {
            inner: WindUkf::new(m, s, x0).py()?,
        })
    }

    /// Propagate over `dt` (s, default: the filter's period) with thrusts `u` (4,) N held.
    #[pyo3(signature = (u, dt=None))]
    fn predict(&mut self, u: &Bound<'_, PyAny>, dt: Option<f64>) -> PyResult<()> {
        let u: Input = vector::<NU>("u", u)?;
        match dt {
            None => self.inner.predict(&u).py(),
            Some(dt) => self.inner.predict_dt(&u, positive("dt", dt)?).py(),
        }
    }

    /// Correct with a measurement `y` (12,: every state component; the filter uses
    /// those of its measurement set).
    fn update(&mut self, y: &Bound<'_, PyAny>) -> PyResult<()> {
        let y: State = vector::<NX>("y", y)?;
        self.inner.update(&y).py()
    }

    /// Estimated augmented state (15,): the 12 states then the wind force (N).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_to_py(py, &self.inner.augmented_state())
    }

    /// Covariance (15, 15) of the augmented state.
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        mat_to_py(py, &self.inner.covariance())
    }

    /// Estimated wind force (3,) N.
    #[getter]
    fn wind<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_to_py(py, &self.inner.wind())
    }
}

/// Rank of the observability matrix of the 15-state augmented model (12 states + wind
/// force) linearized at hover, for the measurement set "report" (eq. 6.16: velocities
/// and Euler rates) or "full" (every state). 15 = fully observable.
#[pyfunction]
#[pyo3(signature = (measurement, params=None))]
pub fn observability_rank(
    measurement: &str,
    params: Option<PyRef<'_, PyParams>>,
) -> PyResult<usize> {
    let m = model(params)?;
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
/// Controller options: `horizon` and `state_constraints` (MPC; defaults 50 and True),
/// `measurement` ("full" | "report", ANDI; default "full"), `fast_path` (MPC; default
/// True). GIL released while it runs.
#[pyfunction]
#[pyo3(signature = (controller, sigmas, duration=60.0, seed=0, hover=None, settle=5.0,
    horizon=None, state_constraints=None, measurement=None, fast_path=None))]
#[allow(clippy::too_many_arguments)]
pub fn ultimate_bound(
    py: Python<'_>,
    controller: &str,
    sigmas: Vec<f64>,
    duration: f64,
    seed: i128,
    hover: Option<&Bound<'_, PyAny>>,
    settle: f64,
    horizon: Option<i64>,
    state_constraints: Option<bool>,
    measurement: Option<&str>,
    fast_path: Option<bool>,
) -> PyResult<PyBoundResult> {
    let mut s = quad_ctrl::bound::BoundSettings {
        duration: positive("duration", duration)?,
        settle: finite("settle", settle)?,
        seed: u64::try_from(seed).map_err(|_| {
            value_error(format!(
                "`seed` must be an integer in [0, 2^64), got {seed}"
            ))
        })?,
        ..Default::default()
    };
    if let Some(h) = hover.filter(|h| !h.is_none()) {
        s.hover = vector::<3>("hover", h)?;
    }
    if let Some(n) = horizon {
        s.options.horizon = usize::try_from(n)
            .ok()
            .filter(|n| *n >= 1)
            .ok_or_else(|| value_error(format!("`horizon` must be an integer >= 1, got {n}")))?;
    }
    if let Some(v) = state_constraints {
        s.options.state_constraints = v;
    }
    if let Some(m) = measurement {
        s.options.measurement = MeasurementSet::from_name(m).map_err(|_| {
            value_error(format!(
                "`measurement` must be \"full\" or \"report\", got {m:?}"
            ))
        })?;
    }
    if let Some(v) = fast_path {
        s.options.fast_path = v;
    }
    if !sigmas.iter().all(|v| v.is_finite() && *v >= 0.0) || sigmas.is_empty() {
        return Err(value_error(
            "`sigmas` must be a non-empty sequence of finite values >= 0 (N)",
        ));
    }
    let name = controller.to_string();
    let r = py
        .detach(|| quad_ctrl::bound::ultimate_bound(&name, &sigmas, &s))
        .map_err(|e| match e {
            quad_ctrl::CtrlError::InvalidSetting {
                name: "controller",
                reason,
            } => value_error(format!("controller '{controller}': {reason}")),
            other => crate::errors::ctrl_error(other),
        })?;
    Ok(PyBoundResult {
        sigma: crate::convert::slice_to_py(py, &r.sigma).unbind(),
        bound: crate::convert::slice_to_py(py, &r.bound).unbind(),
        mean_v: crate::convert::slice_to_py(py, &r.mean_v).unbind(),
        predicted: crate::convert::slice_to_py(py, &r.predicted).unbind(),
        p: mat_to_py(py, &r.p).unbind(),
        a_cl: mat_to_py(py, &r.a_cl).unbind(),
        controller: name,
    })
}

/// A dict of named counters.
fn count_dict<'py>(py: Python<'py>, items: &[(&str, u64)]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in items {
        d.set_item(*k, *v)?;
    }
    Ok(d)
}
