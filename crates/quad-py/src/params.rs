//! `quadrs.Params`: the physical parameters (report Table 3.1), validated on every change.

use crate::convert::{arg, scalar};
use crate::errors::{value_error, IntoPyResult};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple, PyType};
use quad_dyn::Params;

/// Physical parameters of the quadrotor (SI units); defaults are the report's Table 3.1.
///
/// `Params(**overrides)` takes any subset of the fields as keywords. Every field is a
/// property; assigning an invalid value (non-finite, or <= 0 for mass, arm,
/// inertias, kf and g; < 0 for km and drag) raises `ValueError` naming the field and
/// leaves the object unchanged.
#[pyclass(name = "Params", module = "quadrs._quadrs")]
#[derive(Debug, Clone, Copy)]
pub struct PyParams {
    /// The validated parameters.
    pub inner: Params,
}

/// The nine field names, in `Params` order.
pub const FIELDS: [&str; 9] = ["mass", "arm", "ix", "iy", "iz", "kf", "km", "drag", "g"];

impl PyParams {
    /// Validate `p` (every field, and the hover thrust, which must not overflow).
    fn check(p: &Params) -> PyResult<()> {
        p.validate().py()?;
        if !p.hover_thrust().is_finite() {
            return Err(value_error(format!(
                "`mass` x `g` overflows float64 (mass = {}, g = {})",
                p.mass, p.g
            )));
        }
        Ok(())
    }

    fn set(
        &mut self,
        name: &str,
        v: &Bound<'_, PyAny>,
        f: impl FnOnce(&mut Params, f64),
    ) -> PyResult<()> {
        let v: f64 = scalar(name, v)?;
        let mut p = self.inner;
        f(&mut p, v);
        Self::check(&p)?;
        self.inner = p;
        Ok(())
    }

    /// The parameters of an optional `Params` argument, defaults if `None`.
    pub fn or_default(p: Option<PyRef<'_, PyParams>>) -> Params {
        p.map(|p| p.inner).unwrap_or_default()
    }

    fn values(&self) -> [f64; 9] {
        let p = &self.inner;
        [p.mass, p.arm, p.ix, p.iy, p.iz, p.kf, p.km, p.drag, p.g]
    }
}

#[pymethods]
impl PyParams {
    #[new]
    #[pyo3(signature = (*, mass=None, arm=None, ix=None, iy=None, iz=None, kf=None, km=None, drag=None, g=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        #[pyo3(from_py_with = arg::mass)] mass: Option<f64>,
        #[pyo3(from_py_with = arg::arm)] arm: Option<f64>,
        #[pyo3(from_py_with = arg::ix)] ix: Option<f64>,
        #[pyo3(from_py_with = arg::iy)] iy: Option<f64>,
        #[pyo3(from_py_with = arg::iz)] iz: Option<f64>,
        #[pyo3(from_py_with = arg::kf)] kf: Option<f64>,
        #[pyo3(from_py_with = arg::km)] km: Option<f64>,
        #[pyo3(from_py_with = arg::drag)] drag: Option<f64>,
        #[pyo3(from_py_with = arg::g)] g: Option<f64>,
    ) -> PyResult<Self> {
        let d = Params::default();
        let p = Params {
            mass: mass.unwrap_or(d.mass),
            arm: arm.unwrap_or(d.arm),
            ix: ix.unwrap_or(d.ix),
            iy: iy.unwrap_or(d.iy),
            iz: iz.unwrap_or(d.iz),
            kf: kf.unwrap_or(d.kf),
            km: km.unwrap_or(d.km),
            drag: drag.unwrap_or(d.drag),
            g: g.unwrap_or(d.g),
        };
        Self::check(&p)?;
        Ok(Self { inner: p })
    }

    /// Mass m (kg).
    #[getter]
    fn mass(&self) -> f64 {
        self.inner.mass
    }
    #[setter]
    fn set_mass(&mut self, v: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set("mass", v, |p, v| p.mass = v)
    }
    /// Arm length l, centre of mass to rotor axis (m).
    #[getter]
    fn arm(&self) -> f64 {
        self.inner.arm
    }
    #[setter]
    fn set_arm(&mut self, v: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set("arm", v, |p, v| p.arm = v)
    }
    /// Inertia about body x (kg m^2).
    #[getter]
    fn ix(&self) -> f64 {
        self.inner.ix
    }
    #[setter]
    fn set_ix(&mut self, v: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set("ix", v, |p, v| p.ix = v)
    }
    /// Inertia about body y (kg m^2).
    #[getter]
    fn iy(&self) -> f64 {
        self.inner.iy
    }
    #[setter]
    fn set_iy(&mut self, v: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set("iy", v, |p, v| p.iy = v)
    }
    /// Inertia about body z (kg m^2).
    #[getter]
    fn iz(&self) -> f64 {
        self.inner.iz
    }
    #[setter]
    fn set_iz(&mut self, v: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set("iz", v, |p, v| p.iz = v)
    }
    /// Thrust coefficient Kf, f = Kf w^2 (N s^2/rad^2).
    #[getter]
    fn kf(&self) -> f64 {
        self.inner.kf
    }
    #[setter]
    fn set_kf(&mut self, v: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set("kf", v, |p, v| p.kf = v)
    }
    /// Drag-moment coefficient Km, tau = Km w^2 (N m s^2/rad^2).
    #[getter]
    fn km(&self) -> f64 {
        self.inner.km
    }
    #[setter]
    fn set_km(&mut self, v: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set("km", v, |p, v| p.km = v)
    }
    /// Linear translational drag coefficient A, force -A v (N s/m).
    #[getter]
    fn drag(&self) -> f64 {
        self.inner.drag
    }
    #[setter]
    fn set_drag(&mut self, v: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set("drag", v, |p, v| p.drag = v)
    }
    /// Gravitational acceleration (m/s^2).
    #[getter]
    fn g(&self) -> f64 {
        self.inner.g
    }
    #[setter]
    fn set_g(&mut self, v: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set("g", v, |p, v| p.g = v)
    }

    /// Per-rotor thrust at hover, m g / 4 (N).
    #[getter]
    fn hover_thrust(&self) -> f64 {
        self.inner.hover_thrust()
    }

    /// The fields as a dict (SI units).
    #[allow(clippy::wrong_self_convention)] // Python name; pyo3 methods take &self
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in FIELDS.iter().zip(self.values()) {
            d.set_item(*k, v)?;
        }
        Ok(d)
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyParams>()
            .map(|o| o.borrow().inner == self.inner)
            .unwrap_or(false)
    }

    /// Pickle support ([`crate::pickle`]): the nine fields in [`FIELDS`] order.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let state = (crate::pickle::FORMAT, slf.borrow().values()).into_pyobject(slf.py())?;
        crate::pickle::reduce(slf.as_any(), state)
    }

    /// Rebuild parameters from the state of `__reduce__` (used by pickle); validated
    /// like any other.
    #[classmethod]
    fn _from_state(_cls: &Bound<'_, PyType>, state: &Bound<'_, PyAny>) -> PyResult<Self> {
        let p = crate::pickle::parts("Params", state, 1)?;
        let v: [f64; 9] = crate::pickle::get("Params", "fields", &p[0])?;
        let p = Params {
            mass: v[0],
            arm: v[1],
            ix: v[2],
            iy: v[3],
            iz: v[4],
            kf: v[5],
            km: v[6],
            drag: v[7],
            g: v[8],
        };
        Self::check(&p)?;
        Ok(Self { inner: p })
    }

    fn __repr__(&self) -> String {
        let body = FIELDS
            .iter()
            .zip(self.values())
            .map(|(k, v)| format!("{k}={v:?}"))
            .collect::<Vec<_>>()
            .join(", ");
        format!("Params({body})")
    }
}
