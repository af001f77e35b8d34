//! `quadrs.WindUkf`, the 15-state wind filter stepped from Python.

use super::not_picklable;
use crate::convert::{arg, mat_to_py, positive, vec_to_py, vector};
use crate::errors::IntoPyResult;
use crate::params::PyParams;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use quad_ctrl::estimation::{MeasurementSet, WindUkf, WindUkfSettings};
use quad_dyn::{Input, Quadrotor, State, NU, NX};

fn model(params: Option<PyRef<'_, PyParams>>) -> PyResult<Quadrotor> {
    Quadrotor::new(PyParams::or_default(params)).py()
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
