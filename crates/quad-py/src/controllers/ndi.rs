//! `quadrs.Ndi`.

use super::{control_true_state, not_picklable, rows_arg, setup, spec};
use crate::convert::{arg, vector};
use crate::errors::IntoPyResult;
use crate::params::PyParams;
use crate::sim::options_from_dict;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quad_ctrl::control::ndi::Ndi;
use quad_ctrl::factory::{ControllerKind, ControllerSpec};
use quad_ctrl::Controller;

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
