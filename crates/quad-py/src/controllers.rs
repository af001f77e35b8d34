//! Controller and estimator objects stepped from Python: `Lqr`, `Ndi`, `Andi`, `Mpc`,
//! `WindUkf`.
//!
//! Each class wraps the Rust type. Its settings come from the one factory
//! ([`quad_ctrl::factory::ControllerSpec::parse`]), the same option parsing as
//! `simulate`, so a keyword means the same thing in both; the constructor arguments
//! (`dt`, `reference`, `params`) make the [`Setup`] the defaults are taken from.

use crate::convert::{arg, finite, mat_to_py, positive, rows, vec_to_py, vector};
use crate::errors::{internal_error, IntoPyResult};
use crate::interrupt::{guarded, interruptible, lock};
use crate::params::PyParams;
use crate::sim::{options_from_dict, reference_arg};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quad_ctrl::control::andi::Andi;
use quad_ctrl::control::lqr::Lqr;
use quad_ctrl::control::mpc::fast::{DeclineReason, FastOutcome};
use quad_ctrl::control::mpc::{Mpc, MpcSettings};
use quad_ctrl::control::ndi::Ndi;
use quad_ctrl::estimation::{MeasurementSet, WindUkf, WindUkfSettings};
use quad_ctrl::factory::{ControllerKind, ControllerSpec, OptValue, Options, Setup};
use quad_ctrl::{Controller, CtrlError, Observation};
use quad_dyn::{AnyReference, Input, Quadrotor, State, NU, NX};
use std::sync::{Arc, Mutex};

fn model(params: Option<PyRef<'_, PyParams>>) -> PyResult<Quadrotor> {
    Quadrotor::new(PyParams::or_default(params)).py()
}

fn parse_reference(v: Option<&Bound<'_, PyAny>>) -> PyResult<AnyReference> {
    match v {
        Some(v) if !v.is_none() => reference_arg(v),
        _ => Ok(AnyReference::default()),
    }
}

/// The setup of a stepped controller: S1's limits, sensors and vz requirement, with
/// the constructor's control period, reference and parameters.
fn setup(
    dt: f64,
    reference: Option<&Bound<'_, PyAny>>,
    params: Option<PyRef<'_, PyParams>>,
) -> PyResult<Setup> {
    Ok(Setup {
        params: PyParams::or_default(params),
        dt: positive("dt", dt)?,
        reference: parse_reference(reference)?,
        ..Setup::default()
    })
}

/// The settings of `kind` for `setup` with `options`, through the factory.
fn spec(kind: ControllerKind, setup: &Setup, options: Options) -> PyResult<ControllerSpec> {
    let s = ControllerSpec::parse(kind, setup, options).py()?;
    s.validate().py()?;
    Ok(s)
}

fn rows_arg(obj: &Bound<'_, PyAny>, capacity: usize) -> PyResult<Vec<[f64; 7]>> {
    rows::<7>("rows", obj, capacity)
}

fn time(t: f64) -> PyResult<f64> {
    finite("t", t)
}

fn input_or(u: Option<&Bound<'_, PyAny>>, default: Input) -> PyResult<Input> {
    match u {
        Some(u) if !u.is_none() => vector::<NU>("last_input", u),
        _ => Ok(default),
    }
}

/// `control(x, t)` of a controller that uses the true state (LQR, NDI).
fn control_true_state<'py, C: Controller>(
    py: Python<'py>,
    c: &mut C,
    x: &Bound<'py, PyAny>,
    t: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let x: State = vector::<NX>("x", x)?;
    let t = time(t)?;
    // LQR and NDI read only the state; the last input is not used.
    let obs = Observation::perfect(x, Input::zeros());
    let u = c.step(t, &obs).py()?;
    Ok(vec_to_py(py, &u))
}

/// Discrete LQR with saturation on the hover model (report weights by default).
#[pyclass(name = "Lqr", module = "quadrs._quadrs")]
pub struct PyLqr {
    inner: Lqr,
}

#[pymethods]
impl PyLqr {
    #[new]
    #[pyo3(
        signature = (dt=0.02, reference=None, params=None, q=None, r=None),
        text_signature = "(dt=0.02, reference='figure8', params=None, q=None, r=None)"
    )]
    fn new(
        #[pyo3(from_py_with = arg::dt)] dt: f64,
        reference: Option<&Bound<'_, PyAny>>,
        params: Option<PyRef<'_, PyParams>>,
        q: Option<&Bound<'_, PyAny>>,
        r: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let su = setup(dt, reference, params)?;
        let mut o = Options::new();
        if let Some(q) = q.filter(|q| !q.is_none()) {
            o.insert(
                "q",
                OptValue::Floats(vector::<NX>("q", q)?.as_slice().to_vec()),
            );
        }
        if let Some(r) = r.filter(|r| !r.is_none()) {
            o.insert(
                "r",
                OptValue::Floats(vector::<NU>("r", r)?.as_slice().to_vec()),
            );
        }
        let ControllerSpec::Lqr(s) = spec(ControllerKind::Lqr, &su, o)? else {
            unreachable!("the factory returns the kind asked for")
        };
        Ok(Self {
            inner: Lqr::new(su.model().py()?, su.reference, s).py()?,
        })
    }

    /// Rotor thrusts (4,) N for the true state `x` (12,) at time `t` (s).
    fn control<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = arg::t)] t: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        control_true_state(py, &mut self.inner, x, t)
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

    /// Where the last state was with respect to the tilt and rate limits: "not_run",
    /// "inside", "outside" (beyond a limit, being brought back), "lost".
    #[getter]
    fn envelope(&self) -> &'static str {
        self.inner.envelope().as_str()
    }

    /// Hold the point `position` (3,) m with yaw 0 from the next step on, replacing the
    /// reference.
    fn set_hover(&mut self, position: &Bound<'_, PyAny>) -> PyResult<()> {
        let p = vector::<3>("position", position)?;
        self.inner.set_hover(&p).py()
    }

    /// Track setpoint rows (n, 7) `[x y z vx vy vz yaw]` (m, m/s, rad), one per control
    /// period from the next step (for the MPC: one per stage; fewer than horizon + 1 rows
    /// hold the last).
    fn set_reference(&mut self, rows: &Bound<'_, PyAny>) -> PyResult<()> {
        let r = rows_arg(rows, quad_ctrl::control::setpoint::DEFAULT_SETPOINT_ROWS)?;
        self.inner.set_reference(&r).py()
    }

    /// Not picklable: a TypeError saying what to send instead ([`not_picklable`]).
    fn __reduce__(&self) -> PyResult<()> {
        Err(not_picklable("Lqr"))
    }
}

/// Nonlinear dynamic inversion (report ch. 5) on the true state.
#[pyclass(name = "Ndi", module = "quadrs._quadrs")]
pub struct PyNdi {
    inner: Ndi,
}

#[pymethods]
impl PyNdi {
    #[new]
    #[pyo3(
        signature = (dt=0.02, reference=None, params=None, **gains),
        text_signature = "(dt=0.02, reference='figure8', params=None, **gains)"
    )]
    fn new(
        #[pyo3(from_py_with = arg::dt)] dt: f64,
        reference: Option<&Bound<'_, PyAny>>,
        params: Option<PyRef<'_, PyParams>>,
        gains: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let su = setup(dt, reference, params)?;
        let ControllerSpec::Ndi(s) = spec(ControllerKind::Ndi, &su, options_from_dict(gains)?)?
        else {
            unreachable!("the factory returns the kind asked for")
        };
        Ok(Self {
            inner: Ndi::new(su.model().py()?, su.reference, s).py()?,
        })
    }

    /// Rotor thrusts (4,) N for the true state `x` (12,) at time `t` (s).
    fn control<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = arg::t)] t: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        control_true_state(py, &mut self.inner, x, t)
    }

    /// Forget the integrators.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// Where the last state was with respect to the tilt and rate limits: "not_run",
    /// "inside", "outside" (beyond a limit, being brought back), "lost".
    #[getter]
    fn envelope(&self) -> &'static str {
        self.inner.envelope().as_str()
    }

    /// Hold the point `position` (3,) m with yaw 0 from the next step on, replacing the
    /// reference.
    fn set_hover(&mut self, position: &Bound<'_, PyAny>) -> PyResult<()> {
        let p = vector::<3>("position", position)?;
        self.inner.set_hover(&p).py()
    }

    /// Track setpoint rows (n, 7) `[x y z vx vy vz yaw]` (m, m/s, rad), one per control
    /// period from the next step (for the MPC: one per stage; fewer than horizon + 1 rows
    /// hold the last).
    fn set_reference(&mut self, rows: &Bound<'_, PyAny>) -> PyResult<()> {
        let r = rows_arg(rows, quad_ctrl::control::setpoint::DEFAULT_SETPOINT_ROWS)?;
        self.inner.set_reference(&r).py()
    }

    /// Not picklable: a TypeError saying what to send instead ([`not_picklable`]).
    fn __reduce__(&self) -> PyResult<()> {
        Err(not_picklable("Ndi"))
    }
}

/// Adaptive NDI (report ch. 6.3): NDI on the wind UKF's estimates, wind compensated.
#[pyclass(name = "Andi", module = "quadrs._quadrs")]
pub struct PyAndi {
    inner: Andi,
    hover: Input,
}

#[pymethods]
impl PyAndi {
    #[new]
    #[pyo3(
        signature = (dt=0.02, reference=None, params=None, measurement="full", wind_compensation=true, **gains),
        text_signature = "(dt=0.02, reference='figure8', params=None, measurement='full', wind_compensation=True, **gains)"
    )]
    fn new(
        #[pyo3(from_py_with = arg::dt)] dt: f64,
        reference: Option<&Bound<'_, PyAny>>,
        params: Option<PyRef<'_, PyParams>>,
        measurement: &str,
        wind_compensation: bool,
        gains: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let su = setup(dt, reference, params)?;
        let mut o = options_from_dict(gains)?;
        o.insert("measurement", OptValue::Str(measurement.to_string()));
        o.insert("wind_compensation", OptValue::Bool(wind_compensation));
        let ControllerSpec::Andi(s) = spec(ControllerKind::Andi, &su, o)? else {
            unreachable!("the factory returns the kind asked for")
        };
        let m = su.model().py()?;
        Ok(Self {
            inner: Andi::new(m, su.reference, s).py()?,
            hover: m.hover_input(),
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
        #[pyo3(from_py_with = arg::t)] t: f64,
        last_input: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let y: State = vector::<NX>("y", y)?;
        let obs = Observation {
            state: y,
            measurement: y,
            last_input: input_or(last_input, self.hover)?,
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

    /// Where the last estimate was with respect to the tilt and rate limits: "not_run",
    /// "inside", "outside" (beyond a limit, being brought back), "lost".
    #[getter]
    fn envelope(&self) -> &'static str {
        self.inner.envelope().as_str()
    }

    /// Hold the point `position` (3,) m with yaw 0 from the next step on, replacing the
    /// reference.
    fn set_hover(&mut self, position: &Bound<'_, PyAny>) -> PyResult<()> {
        let p = vector::<3>("position", position)?;
        self.inner.set_hover(&p).py()
    }

    /// Track setpoint rows (n, 7) `[x y z vx vy vz yaw]` (m, m/s, rad), one per control
    /// period from the next step (for the MPC: one per stage; fewer than horizon + 1 rows
    /// hold the last).
    fn set_reference(&mut self, rows: &Bound<'_, PyAny>) -> PyResult<()> {
        let r = rows_arg(rows, quad_ctrl::control::setpoint::DEFAULT_SETPOINT_ROWS)?;
        self.inner.set_reference(&r).py()
    }

    /// Not picklable: a TypeError saying what to send instead ([`not_picklable`]).
    fn __reduce__(&self) -> PyResult<()> {
        Err(not_picklable("Andi"))
    }
}

/// Constrained linear MPC (report ch. 4): a certified fast path ahead of Clarabel, the
/// QP built once.
///
/// Construction runs on a worker thread ([`interruptible`]: at `horizon` = 10 000 it
/// takes 0.6 s and 0.6 GB). A step runs inline (GIL released) while its work bound is
/// at most [`INLINE_STEP_WORK`]; beyond, on a worker thread, interruptibly. The MPC sits
/// behind a mutex so that the step of an interrupted call, which finishes on its worker,
/// is waited for (with Ctrl-C checked) by the next call instead of racing it.
#[pyclass(name = "Mpc", module = "quadrs._quadrs", frozen)]
pub struct PyMpc {
    inner: Arc<Mutex<Mpc>>,
    /// Whether a step runs on a worker thread ([`step_is_long`]).
    long_steps: bool,
}

/// A bound on the work of one MPC step, `horizon x (max_iter + admm_max_iter +
/// ipm_max_iter)`, or `horizon x max_work` when that work budget is smaller: each
/// Clarabel, ADMM and interior-point iteration costs time linear in the horizon.
pub fn step_work(s: &MpcSettings) -> u128 {
    let admm = if s.fast_path {
        s.fast.admm_max_iter as u128 + s.fast.ipm_max_iter as u128
    } else {
        0
    };
    let mut units = u128::from(s.max_iter) + admm;
    if s.max_work > 0 {
        units = units.min(u128::from(s.max_work));
    }
    (s.horizon as u128) * units
}

/// Largest [`step_work`] of a step run inline: the defaults (100 Clarabel and 200 ADMM
/// iterations) at horizon 200, the longest horizon the README times. Measured on the
/// 2-core machine: the slowest of 30 random cold steps (positions to 50 m, speeds to
/// 20 m/s) took 0.16 s at N = 200; at N = 1000, 1.1 s, and at N = 10 000, 20 s (Clarabel
/// at its 100-iteration limit), which is why longer steps run interruptibly.
pub const INLINE_STEP_WORK: u128 = 200 * (100 + 200);

/// Whether a step with settings `s` runs on a worker thread.
pub fn step_is_long(s: &MpcSettings) -> bool {
    step_work(s) > INLINE_STEP_WORK
}

impl PyMpc {
    fn lock<'a>(&'a self, py: Python<'_>) -> PyResult<std::sync::MutexGuard<'a, Mpc>> {
        lock(py, &self.inner)
    }
}

#[pymethods]
impl PyMpc {
    #[new]
    #[pyo3(
        signature = (horizon=50, dt=0.02, state_constraints=true, reference=None, params=None, **options),
        text_signature = "(horizon=50, dt=0.02, state_constraints=True, reference='figure8', params=None, **options)"
    )]
    fn new(
        py: Python<'_>,
        #[pyo3(from_py_with = arg::horizon)] horizon: i64,
        #[pyo3(from_py_with = arg::dt)] dt: f64,
        state_constraints: bool,
        reference: Option<&Bound<'_, PyAny>>,
        params: Option<PyRef<'_, PyParams>>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let su = setup(dt, reference, params)?;
        let mut o = options_from_dict(options)?;
        o.insert("horizon", OptValue::Int(horizon));
        o.insert("state_constraints", OptValue::Bool(state_constraints));
        let ControllerSpec::Mpc(s) = spec(ControllerKind::Mpc, &su, o)? else {
            unreachable!("the factory returns the kind asked for")
        };
        let m = su.model().py()?;
        let reference = su.reference;
        let inner = interruptible(py, move |_| Mpc::new(m, reference, s))?.py()?;
        Ok(Self {
            inner: Arc::new(Mutex::new(inner)),
            long_steps: step_is_long(&s),
        })
    }

    /// Rotor thrusts (4,) N for the true state `x` (12,) at time `t` (s), GIL released.
    ///
    /// With `offset_free=True` the wind UKF is fed `measurement` (12,: every state
    /// component; default `x`, a perfect sensor) and `last_input`, the thrusts applied
    /// over the last period (4,) N (default: this MPC's last command, which is what the
    /// plant applies within the rotor limits). Without it both are checked and unused.
    /// A long step (a long horizon or high iteration limits) stops on Ctrl-C.
    #[pyo3(signature = (x, t, measurement=None, last_input=None))]
    fn control<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = arg::t)] t: f64,
        measurement: Option<&Bound<'py, PyAny>>,
        last_input: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x: State = vector::<NX>("x", x)?;
        let y: State = match measurement {
            Some(m) if !m.is_none() => vector::<NX>("measurement", m)?,
            _ => x,
        };
        let last_input = match last_input {
            Some(u) if !u.is_none() => Some(vector::<NU>("last_input", u)?),
            _ => None,
        };
        let t = time(t)?;
        let step = move |m: &mut Mpc| -> Result<Input, CtrlError> {
            let obs = Observation {
                state: x,
                measurement: y,
                last_input: last_input.unwrap_or_else(|| m.last_command()),
            };
            m.step(t, &obs)
        };
        let u = if self.long_steps {
            let shared = Arc::clone(&self.inner);
            interruptible(py, move |_| {
                // Poisoned only by a panic in an earlier step (then `None`).
                shared.lock().ok().map(|mut m| step(&mut m))
            })?
            .ok_or_else(|| internal_error("internal error in quadrs (please report): an earlier call panicked and left this Mpc unusable; build a new one"))?
        } else {
            let mut guard = self.lock(py)?;
            let m: &mut Mpc = &mut guard;
            guarded(py, || step(m))?
        }
        .py()?;
        Ok(vec_to_py(py, &u))
    }

    /// The external force (3,) N held over the prediction: the UKF's estimate with
    /// `offset_free=True`, else zero.
    #[getter]
    fn disturbance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(vec_to_py(py, &self.lock(py)?.disturbance()))
    }

    /// Wall time of the last QP solve (s).
    #[getter]
    fn last_solve_time(&self, py: Python<'_>) -> PyResult<f64> {
        Ok(self.lock(py)?.last_solve_time())
    }

    /// What the last step applied: "not_run", "solved", "fallback_shifted", "fallback_lqr",
    /// "deadline" (the `deadline` passed first), "work_budget" (`max_work` ran out first).
    #[getter]
    fn last_status(&self, py: Python<'_>) -> PyResult<&'static str> {
        Ok(self.lock(py)?.last_status().as_str())
    }

    /// Step counters: solved, fallback_shifted, fallback_lqr, deadline, work_budget (these
    /// add up to the steps taken) and failed solves by cause.
    #[getter]
    fn status_counts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.lock(py)?.status_counts();
        count_dict(
            py,
            &[
                ("solved", c.solved),
                ("fallback_shifted", c.fallback_shifted),
                ("fallback_lqr", c.fallback_lqr),
                ("deadline", c.deadline),
                ("work_budget", c.work_budget),
                ("max_iterations", c.max_iterations),
                ("time_limit", c.time_limit),
                ("infeasible", c.infeasible),
                ("almost_solved", c.almost_solved),
                ("numerical", c.numerical),
            ],
        )
    }

    /// Which path answered each step: "unconstrained", "active_set" and
    /// "interior_point" (the certified fast path's tiers) and "clarabel" (the general
    /// interior-point solver behind it); these four add up to the steps that reached a
    /// solver. "active_set_from_admm" counts the "active_set" steps whose guess came from
    /// the ADMM predictor (cold starts).
    #[getter]
    fn path_counts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.lock(py)?.path_counts();
        count_dict(
            py,
            &[
                ("unconstrained", c.unconstrained),
                ("active_set", c.active_set),
                ("clarabel", c.clarabel),
                ("active_set_from_admm", c.admm),
                ("interior_point", c.interior_point),
            ],
        )
    }

    /// Which path answered the last step: "none", "unconstrained", "active_set",
    /// "interior_point", "clarabel".
    #[getter]
    fn last_path(&self, py: Python<'_>) -> PyResult<&'static str> {
        Ok(self.lock(py)?.last_path().as_str())
    }

    /// What the fast path answered at the last step, or None (no step yet, or the fast
    /// path is off): {"outcome": "unconstrained"}, {"outcome": "active_set",
    /// "corrections": int, "active": int, "admm_iterations": int} (admm_iterations > 0
    /// when the guess came from the ADMM predictor), {"outcome": "interior_point",
    /// "iterations": int, "active": int}, or {"outcome": "declined",
    /// "reason": "too_many_active" | "no_certificate" | "degenerate" | "non_finite"}.
    #[getter]
    fn last_fast_outcome<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(out) = self.lock(py)?.last_fast_outcome() else {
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
            FastOutcome::InteriorPoint {
                iterations,
                active,
                polished,
            } => {
                d.set_item("outcome", "interior_point")?;
                d.set_item("iterations", iterations)?;
                d.set_item("active", active)?;
                d.set_item("polished", polished)?;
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
                        DeclineReason::Deadline => "deadline",
                        DeclineReason::WorkBudget => "work_budget",
                    },
                )?;
            }
        }
        Ok(Some(d))
    }

    /// Prediction horizon (steps).
    #[getter]
    fn horizon(&self, py: Python<'_>) -> PyResult<usize> {
        Ok(self.lock(py)?.settings().horizon)
    }

    /// Forget the plan and the counters.
    fn reset(&self, py: Python<'_>) -> PyResult<()> {
        self.lock(py)?.reset();
        Ok(())
    }

    /// Where the last state was with respect to the tilt and rate limits, beside
    /// `last_status` (which may say "solved" while the vehicle tumbles): "not_run",
    /// "inside", "outside" (beyond a limit, being brought back), "lost".
    #[getter]
    fn envelope(&self, py: Python<'_>) -> PyResult<&'static str> {
        Ok(self.lock(py)?.envelope().as_str())
    }

    /// Hold the point `position` (3,) m with yaw 0 from the next step on, replacing the
    /// reference.
    fn set_hover(&self, py: Python<'_>, position: &Bound<'_, PyAny>) -> PyResult<()> {
        let p = vector::<3>("position", position)?;
        self.lock(py)?.set_hover(&p).py()
    }

    /// Track setpoint rows (n, 7) `[x y z vx vy vz yaw]` (m, m/s, rad), one per control
    /// period from the next step (for the MPC: one per stage; fewer than horizon + 1 rows
    /// hold the last).
    fn set_reference(&self, py: Python<'_>, rows: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut m = self.lock(py)?;
        let r = rows_arg(rows, m.settings().horizon + 1)?;
        m.set_reference(&r).py()
    }

    /// Not picklable: a TypeError saying what to send instead ([`not_picklable`]).
    fn __reduce__(&self) -> PyResult<()> {
        Err(not_picklable("Mpc"))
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
        #[pyo3(from_py_with = arg::dt)] dt: f64,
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
    fn predict(
        &mut self,
        u: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = arg::opt_dt)] dt: Option<f64>,
    ) -> PyResult<()> {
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

    /// Not picklable: a TypeError saying what to send instead ([`not_picklable`]).
    fn __reduce__(&self) -> PyResult<()> {
        Err(not_picklable("WindUkf"))
    }
}

/// A dict of named counters.
fn count_dict<'py>(py: Python<'py>, items: &[(&str, u64)]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in items {
        d.set_item(*k, *v)?;
    }
    Ok(d)
}

/// The error of pickling a controller or filter object: its state (filters, integrators,
/// setpoints, the MPC's warm start) is the point of the object and no copy of it is kept
/// in a form that can be rebuilt, so a pickle would silently become a fresh object.
fn not_picklable(class: &str) -> PyErr {
    pyo3::exceptions::PyTypeError::new_err(format!(
        "cannot pickle quadrs.{class}: it holds the state of a run (filters, integrators, \
         setpoints) that a copy would lose. Send what builds it instead (its constructor \
         arguments, or a simulate_many configuration such as {{'controller': 'lqr'}}) and \
         build it where it runs"
    ))
}
