//! `quadrs.Mpc`, and when its step runs on a worker thread.

use super::{not_picklable, rows_arg, setup, spec, time};
use crate::convert::{arg, vec_to_py, vector};
use crate::errors::{internal_error, IntoPyResult};
use crate::interrupt::{guarded, interruptible, lock};
use crate::params::PyParams;
use crate::sim::options_from_dict;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quad_ctrl::control::mpc::fast::{DeclineReason, FastOutcome};
use quad_ctrl::control::mpc::{Mpc, MpcSettings};
use quad_ctrl::factory::{ControllerKind, ControllerSpec, OptValue};
use quad_ctrl::{Controller, CtrlError, Observation};
use quad_dyn::{Input, State, NU, NX};
use std::sync::{Arc, Mutex};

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

/// A dict of named counters.
fn count_dict<'py>(py: Python<'py>, items: &[(&str, u64)]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in items {
        d.set_item(*k, *v)?;
    }
    Ok(d)
}
