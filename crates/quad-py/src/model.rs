//! Bindings of the model: dynamics, RK4, figure-8, hover
//! linearization and zero-order-hold discretization.

use crate::convert::{
    arg, finite, mat_to_py, matrix, positive, vec_to_py, vector, vector_or_zeros,
};
use crate::errors::{value_error, IntoPyResult};
use crate::params::PyParams;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use quad_dyn::{Figure8, Input, Quadrotor, Reference, State, NU, NX};

/// A pair of matrices returned to Python, e.g. `(A, B)`.
type MatPair<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);
/// Three vectors returned to Python, e.g. `(pos, vel, acc)`.
type Vec3Triple<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
);

fn model(params: Option<PyRef<'_, PyParams>>) -> PyResult<Quadrotor> {
    Quadrotor::new(PyParams::or_default(params)).py()
}

/// Reject a non-finite model output (the Euler-angle model is singular at
/// theta = +-pi/2, and extreme states overflow) instead of returning NaN.
fn finite_output(x: State) -> PyResult<State> {
    if x.iter().all(|v| v.is_finite()) {
        Ok(x)
    } else {
        Err(value_error(
            "`x`: the model is undefined at this state (pitch at +-pi/2 or overflow)",
        ))
    }
}

/// State derivative x' = f(x) + g(x) u + F_wind / m (report eq. 2.31, with the errata of
/// docs/model.md). `x` (12,), `u` rotor thrusts (4,) in N, `wind` inertial force (3,) in N.
#[pyfunction]
#[pyo3(signature = (x, u, wind=None, params=None))]
pub fn dynamics<'py>(
    py: Python<'py>,
    x: &Bound<'py, PyAny>,
    u: &Bound<'py, PyAny>,
    wind: Option<&Bound<'py, PyAny>>,
    params: Option<PyRef<'py, PyParams>>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let m = model(params)?;
    let x: State = vector::<NX>("x", x)?;
    let u: Input = vector::<NU>("u", u)?;
    let w = vector_or_zeros::<3>("wind", wind)?;
    let dx = finite_output(m.derivative(&x, &u, &w))?;
    Ok(vec_to_py(py, &dx))
}

/// One classical RK4 step of length `dt` (s) with `u` and `wind` held over the step.
#[pyfunction]
#[pyo3(signature = (x, u, dt, wind=None, params=None))]
pub fn rk4_step<'py>(
    py: Python<'py>,
    x: &Bound<'py, PyAny>,
    u: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = arg::dt)] dt: f64,
    wind: Option<&Bound<'py, PyAny>>,
    params: Option<PyRef<'py, PyParams>>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let m = model(params)?;
    let x: State = vector::<NX>("x", x)?;
    let u: Input = vector::<NU>("u", u)?;
    let dt = positive("dt", dt)?;
    let w = vector_or_zeros::<3>("wind", wind)?;
    let x1 = finite_output(quad_dyn::rk4_step(&m, &x, &u, &w, dt))?;
    Ok(vec_to_py(py, &x1))
}

/// The report's figure-8 (eq. 3.1-3.3, ramp applied as a factor) at time `t` (s, >= 0):
/// `(pos (3,) m, vel (3,) m/s, acc (3,) m/s^2)`.
#[pyfunction]
#[pyo3(
    signature = (t, amplitude=20.0, omega=std::f64::consts::PI/10.0, tau=10.0),
    text_signature = "(t, amplitude=20.0, omega=0.3141592653589793, tau=10.0)"
)]
pub fn figure8<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = arg::t)] t: f64,
    #[pyo3(from_py_with = arg::amplitude)] amplitude: f64,
    #[pyo3(from_py_with = arg::omega)] omega: f64,
    #[pyo3(from_py_with = arg::tau)] tau: f64,
) -> PyResult<Vec3Triple<'py>> {
    let t = finite("t", t)?;
    if t < 0.0 {
        return Err(value_error(format!("`t` must be >= 0, got {t}")));
    }
    let f = Figure8::new(amplitude, omega, tau).py()?;
    let r = f.sample(t);
    // Extreme (valid) amplitude, omega or tau overflow the derivatives: refuse, never inf.
    if ![r.pos, r.vel, r.acc]
        .iter()
        .all(|v| v.iter().all(|x| x.is_finite()))
    {
        return Err(value_error(format!(
            "`amplitude`, `omega`, `tau`: the figure-8 overflows at t = {t} \
             (amplitude = {amplitude}, omega = {omega}, tau = {tau})"
        )));
    }
    Ok((
        vec_to_py(py, &r.pos),
        vec_to_py(py, &r.vel),
        vec_to_py(py, &r.acc),
    ))
}

/// Continuous-time Jacobians `(A (12,12), B (12,4))` of the model at hover with yaw `yaw` (rad).
#[pyfunction]
#[pyo3(signature = (params=None, yaw=0.0))]
pub fn linearize_hover<'py>(
    py: Python<'py>,
    params: Option<PyRef<'py, PyParams>>,
    #[pyo3(from_py_with = arg::yaw)] yaw: f64,
) -> PyResult<MatPair<'py>> {
    let m = model(params)?;
    let yaw = finite("yaw", yaw)?;
    let (a, b) = quad_dyn::linearize_hover(&m, yaw);
    // Extreme (valid) parameters, e.g. a tiny mass or inertia, overflow the Jacobians.
    if !(a.iter().all(|v| v.is_finite()) && b.iter().all(|v| v.is_finite())) {
        return Err(value_error(
            "`params`: the hover Jacobians overflow (a mass or inertia too small for float64)",
        ));
    }
    Ok((mat_to_py(py, &a), mat_to_py(py, &b)))
}

/// Zero-order-hold discretization at step `dt` (s): `Ad = e^{A dt}`,
/// `Bd = int_0^dt e^{A s} ds B`. `A` (12,12), `B` (12,4) (the model's sizes).
#[pyfunction]
#[pyo3(name = "discretize", signature = (A, B, dt))]
#[allow(non_snake_case)]
pub fn discretize_py<'py>(
    py: Python<'py>,
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = arg::dt)] dt: f64,
) -> PyResult<MatPair<'py>> {
    let a = matrix::<NX, NX>("A", A)?;
    let b = matrix::<NX, NU>("B", B)?;
    let dt = positive("dt", dt)?;
    let (ad, bd) = quad_dyn::discretize(&a, &b, dt).py()?;
    if !(ad.iter().all(|v| v.is_finite()) && bd.iter().all(|v| v.is_finite())) {
        return Err(value_error("`A`: e^{A dt} overflows; reduce dt or |A|"));
    }
    Ok((mat_to_py(py, &ad), mat_to_py(py, &bd)))
}
