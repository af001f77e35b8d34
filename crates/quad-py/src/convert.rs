//! The one thin layer between numpy and nalgebra.
//!
//! Inputs: anything `numpy.asarray(obj, dtype=float64)` accepts (arrays of any
//! numeric dtype, lists, tuples). The shape must match exactly and every entry must
//! be finite; otherwise a `quadrs.DimensionError` (shape) or `quadrs.ConfigError`
//! (NaN/inf, not numeric), both `ValueError`s, naming the argument. Outputs: fresh
//! C-contiguous float64 arrays (row-major, so matrices read as in the equations).

use crate::errors::{dimension_error, value_error};
use nalgebra::{SMatrix, SVector};
use numpy::ndarray::{Array1, Array2};
use numpy::{AllowTypeChange, IntoPyArray, IxDyn, PyArray1, PyArray2, PyArrayLike};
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
