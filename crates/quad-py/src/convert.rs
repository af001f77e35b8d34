//! The one thin layer between numpy and nalgebra.
//!
//! Inputs: anything `numpy.asarray(obj, dtype=float64)` accepts (arrays of any
//! numeric dtype, lists, tuples). The shape must match exactly and every entry must
//! be finite; otherwise a `quadrs.DimensionError` (shape) or `quadrs.ConfigError`
//! (NaN/inf, not numeric), both `ValueError`s, naming the argument. Outputs: fresh
//! C-contiguous float64 arrays (row-major, so matrices read as in the equations).
//!
//! Scalar arguments (`dt`, `t`, `duration`, `horizon`, `seed`, ...) are read by the
//! named converters at the end of this file (`#[pyo3(from_py_with = ...)]`): an int
//! beyond the range of the Rust type is a `quadrs.ConfigError` naming the argument
//! (instead of Python's `OverflowError`), and an array where a number is expected is a
//! `TypeError` (instead of numpy's deprecated size-1 conversion).

use crate::errors::{dimension_error, value_error};
use nalgebra::{SMatrix, SVector};
use numpy::ndarray::{Array1, Array2};
use numpy::PyUntypedArrayMethods;
use numpy::{AllowTypeChange, IntoPyArray, IxDyn, PyArray1, PyArray2, PyArrayLike, PyUntypedArray};
use pyo3::exceptions::{PyOverflowError, PyTypeError};
use pyo3::prelude::*;

/// Read `obj` as a float64 array of any shape; `ValueError` naming `name` if it is not numeric.
fn as_array<'py>(
    name: &str,
    obj: &Bound<'py, PyAny>,
) -> PyResult<PyArrayLike<'py, f64, IxDyn, AllowTypeChange>> {
    obj.extract::<PyArrayLike<'py, f64, IxDyn, AllowTypeChange>>()
        .map_err(|e| value_error(format!("`{name}` must be a numeric array: {e}")))
}

fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn check_finite(name: &str, v: &[f64]) -> PyResult<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(value_error(format!("`{name}` contains NaN or inf")))
    }
}

/// A length-`N` vector of finite floats.
pub fn vector<const N: usize>(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<SVector<f64, N>> {
    let arr = as_array(name, obj)?;
    let view = arr.as_array();
    if view.shape() != [N] {
        return Err(dimension_error(format!(
            "`{name}` must have shape ({N},), got {}",
            shape_str(view.shape())
        )));
    }
    let v = SVector::<f64, N>::from_iterator(view.iter().copied());
    check_finite(name, v.as_slice())?;
    Ok(v)
}

/// An `R x C` matrix of finite floats (numpy shape `(R, C)`).
pub fn matrix<const R: usize, const C: usize>(
    name: &str,
    obj: &Bound<'_, PyAny>,
) -> PyResult<SMatrix<f64, R, C>> {
    let arr = as_array(name, obj)?;
    let view = arr.as_array();
    if view.shape() != [R, C] {
        return Err(dimension_error(format!(
            "`{name}` must have shape ({R}, {C}), got {}",
            shape_str(view.shape())
        )));
    }
    let m = SMatrix::<f64, R, C>::from_fn(|i, j| view[[i, j]]);
    check_finite(name, m.as_slice())?;
    Ok(m)
}

/// An `(n, C)` array of finite floats with `1 <= n <= max_rows` rows, as rows; the row
/// count is checked before anything is copied.
pub fn rows<const C: usize>(
    name: &str,
    obj: &Bound<'_, PyAny>,
    max_rows: usize,
) -> PyResult<Vec<[f64; C]>> {
    let arr = as_array(name, obj)?;
    let view = arr.as_array();
    let shape = view.shape();
    if shape.len() != 2 || shape[1] != C || shape[0] == 0 {
        return Err(dimension_error(format!(
            "`{name}` must have shape (n, {C}) with n >= 1, got {}",
            shape_str(shape)
        )));
    }
    if shape[0] > max_rows {
        return Err(value_error(format!(
            "`{name}` has {} rows, more than the {max_rows} this controller holds",
            shape[0]
        )));
    }
    let out: Vec<[f64; C]> = (0..shape[0])
        .map(|i| std::array::from_fn(|j| view[[i, j]]))
        .collect();
    if !out.iter().flatten().all(|v| v.is_finite()) {
        return Err(value_error(format!("`{name}` contains NaN or inf")));
    }
    Ok(out)
}

/// A 1-D array of any length (finite floats).
pub fn floats_1d(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let arr = as_array(name, obj)?;
    let view = arr.as_array();
    if view.ndim() != 1 {
        return Err(dimension_error(format!(
            "`{name}` must be one-dimensional, got shape {}",
            shape_str(view.shape())
        )));
    }
    let v: Vec<f64> = view.iter().copied().collect();
    check_finite(name, &v)?;
    Ok(v)
}

/// An optional length-`N` vector: `None` gives zeros.
pub fn vector_or_zeros<const N: usize>(
    name: &str,
    obj: Option<&Bound<'_, PyAny>>,
) -> PyResult<SVector<f64, N>> {
    match obj {
        Some(o) if !o.is_none() => vector::<N>(name, o),
        _ => Ok(SVector::<f64, N>::zeros()),
    }
}

/// A finite scalar.
pub fn finite(name: &str, v: f64) -> PyResult<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(value_error(format!("`{name}` must be finite, got {v}")))
    }
}

/// A finite, strictly positive scalar.
pub fn positive(name: &str, v: f64) -> PyResult<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(value_error(format!(
            "`{name}` must be finite and > 0, got {v}"
        )))
    }
}

/// A vector as a fresh `(N,)` array.
pub fn vec_to_py<'py, const N: usize>(
    py: Python<'py>,
    v: &SVector<f64, N>,
) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v.as_slice())
}

/// A matrix as a fresh `(R, C)` array.
pub fn mat_to_py<'py, const R: usize, const C: usize>(
    py: Python<'py>,
    m: &SMatrix<f64, R, C>,
) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((R, C), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// A sequence of vectors as a fresh `(len, N)` array, one row per vector.
pub fn rows_to_py<'py, const N: usize>(
    py: Python<'py>,
    rows: &[SVector<f64, N>],
) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((rows.len(), N), |(k, i)| rows[k][i]).into_pyarray(py)
}

/// A slice as a fresh `(len,)` array.
pub fn slice_to_py<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    Array1::from_vec(v.to_vec()).into_pyarray(py)
}

/// A scalar argument of type `T` named `name`. Out of the range of `T` (an int too
/// large for a float, an `i64` or an `i128`): `ConfigError` naming `name`. A numpy array
/// with dimensions, or any other non-number: `TypeError` naming `name`.
pub fn scalar<'a, 'py, T>(name: &str, obj: &'a Bound<'py, PyAny>) -> PyResult<T>
where
    T: FromPyObject<'a, 'py>,
    T::Error: Into<PyErr>,
{
    if let Ok(a) = obj.cast::<PyUntypedArray>() {
        if a.ndim() > 0 {
            return Err(PyTypeError::new_err(format!(
                "`{name}` must be a number, not an array of shape {}",
                shape_str(a.shape())
            )));
        }
    }
    obj.extract::<T>().map_err(|e| {
        let e: PyErr = e.into();
        let py = obj.py();
        if e.is_instance_of::<PyOverflowError>(py) {
            let text = obj
                .repr()
                .map(|r| r.to_string())
                .unwrap_or_else(|_| "?".into());
            // by characters, not bytes: a repr need not be ASCII
            let n = text.chars().count();
            let shown = if n > 40 {
                format!(
                    "{}... ({n} characters)",
                    text.chars().take(20).collect::<String>()
                )
            } else {
                text
            };
            value_error(format!("`{name}` is out of range: {shown}"))
        } else if e.is_instance_of::<PyTypeError>(py) {
            PyTypeError::new_err(format!("`{name}`: {}", e.value(py)))
        } else {
            e
        }
    })
}

/// Named converters for `#[pyo3(from_py_with = ...)]` (pyo3 takes a path, not a call).
macro_rules! scalar_args {
    ($($f:ident: $t:ty = $name:literal;)*) => {$(
        #[doc = concat!("The argument `", $name, "` as `", stringify!($t), "` ([`scalar`]).")]
        pub fn $f(obj: &Bound<'_, PyAny>) -> PyResult<$t> {
            scalar::<$t>($name, obj)
        }
    )*};
}

/// Converters of the scalar arguments, one per argument name.
pub mod arg {
    use super::scalar;
    use pyo3::prelude::*;

    /// `sigmas` of `ultimate_bound`: a 1-D numeric array ([`super::floats_1d`]).
    pub fn sigmas(obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        super::floats_1d("sigmas", obj)
    }

    scalar_args! {
        dt: f64 = "dt";
        opt_dt: Option<f64> = "dt";
        t: f64 = "t";
        amplitude: f64 = "amplitude";
        omega: f64 = "omega";
        tau: f64 = "tau";
        yaw: f64 = "yaw";
        duration: f64 = "duration";
        control_rate: f64 = "control_rate";
        settle: f64 = "settle";
        seed: i128 = "seed";
        horizon: i64 = "horizon";
        starts: i128 = "starts";
        motor_tau: f64 = "motor_tau";
        workers: Option<i64> = "workers";
        mass: Option<f64> = "mass";
        arm: Option<f64> = "arm";
        ix: Option<f64> = "ix";
        iy: Option<f64> = "iy";
        iz: Option<f64> = "iz";
        kf: Option<f64> = "kf";
        km: Option<f64> = "km";
        drag: Option<f64> = "drag";
        g: Option<f64> = "g";
    }
}
