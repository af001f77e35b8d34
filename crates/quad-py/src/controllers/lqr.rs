//! `quadrs.Lqr`.

use super::{control_true_state, not_picklable, rows_arg, setup, spec};
use crate::convert::{arg, mat_to_py, vector};
use crate::errors::IntoPyResult;
use crate::params::PyParams;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use quad_ctrl::control::lqr::Lqr;
use quad_ctrl::factory::{ControllerKind, ControllerSpec, OptValue, Options};
use quad_ctrl::Controller;
use quad_dyn::{NU, NX};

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
