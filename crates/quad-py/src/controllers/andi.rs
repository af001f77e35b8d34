//! `quadrs.Andi`.

use super::{not_picklable, rows_arg, setup, spec, time};
use crate::convert::{arg, vec_to_py, vector};
use crate::errors::IntoPyResult;
use crate::params::PyParams;
use crate::sim::options_from_dict;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quad_ctrl::control::andi::Andi;
use quad_ctrl::factory::{ControllerKind, ControllerSpec, OptValue};
use quad_ctrl::{Controller, Observation};
use quad_dyn::{Input, State, NU, NX};

fn input_or(u: Option<&Bound<'_, PyAny>>, default: Input) -> PyResult<Input> {
    match u {
        Some(u) if !u.is_none() => vector::<NU>("last_input", u),
        _ => Ok(default),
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
