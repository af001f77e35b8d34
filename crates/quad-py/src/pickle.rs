//! Pickling of what a sweep takes and returns (`Params`, `SimResult`, `BoundResult`,
//! `EnvelopeResult`), so that results cross process boundaries (Dask, `multiprocessing`,
//! `concurrent.futures`) unchanged.
//!
//! Each class's `__reduce__` returns `(cls._from_state, (state,))`: `state` is a tuple
//! of a format number ([`FORMAT`]), plain Python values and the object's own float64 /
//! bool numpy arrays, which pickle bit for bit. `_from_state` (a class method, so that
//! pickle finds it through the class: `getattr(quadrs._quadrs.SimResult, "_from_state")`)
//! checks every part (dtype, shape, names) and rebuilds the Rust value; a state that does
//! not fit is a `ConfigError` naming the class, never a panic.
//!
//! The readers here take arrays exactly as pickled: float64 or bool, any length
//! (zero included), every bit kept (no finiteness check: a state is a copy, not input).

use crate::errors::value_error;
use nalgebra::SVector;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

/// Version of the state layout; a state of another version is refused.
pub const FORMAT: u32 = 1;

/// `(cls._from_state, (state,))` for the object `obj`.
pub fn reduce<'py>(
    obj: &Bound<'py, PyAny>,
    state: Bound<'py, PyTuple>,
) -> PyResult<Bound<'py, PyTuple>> {
    let restore = obj.get_type().getattr("_from_state")?;
    let args = PyTuple::new(obj.py(), [state])?;
    PyTuple::new(obj.py(), [restore, args.into_any()])
}

/// The error for a state that does not fit `class`.
pub fn bad_state(class: &str, detail: impl std::fmt::Display) -> PyErr {
    value_error(format!(
        "not a pickled quadrs.{class} of this version (format {FORMAT}): {detail}"
    ))
}

/// Split a state into its parts after checking the format number and the length.
pub fn parts<'py>(
    class: &str,
    state: &Bound<'py, PyAny>,
    len: usize,
) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let t = state
        .cast::<PyTuple>()
        .map_err(|_| bad_state(class, "the state is not a tuple"))?;
    if t.len() != len + 1 {
        return Err(bad_state(
            class,
            format!("{} parts, expected {}", t.len(), len + 1),
        ));
    }
    let format: u32 = t
        .get_item(0)?
        .extract()
        .map_err(|_| bad_state(class, "no format number"))?;
    if format != FORMAT {
        return Err(bad_state(class, format!("format {format}")));
    }
    Ok(t.iter().skip(1).collect())
}

/// A part of type `T`.
pub fn get<'a, 'py, T>(class: &str, what: &str, v: &'a Bound<'py, PyAny>) -> PyResult<T>
where
    T: FromPyObject<'a, 'py>,
{
    v.extract::<T>()
        .map_err(|_| bad_state(class, format!("`{what}` has the wrong type")))
}

/// A 1-D float64 array, every value as stored.
pub fn f64s(class: &str, what: &str, v: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let a = v
        .cast::<PyArray1<f64>>()
        .map_err(|_| bad_state(class, format!("`{what}` is not a 1-D float64 array")))?;
    Ok(a.readonly().as_array().iter().copied().collect())
}

/// A 1-D bool array.
pub fn bools(class: &str, what: &str, v: &Bound<'_, PyAny>) -> PyResult<Vec<bool>> {
    let a = v
        .cast::<PyArray1<bool>>()
        .map_err(|_| bad_state(class, format!("`{what}` is not a 1-D bool array")))?;
    Ok(a.readonly().as_array().iter().copied().collect())
}

/// An `(n, N)` float64 array as `n` vectors.
pub fn f64_rows<const N: usize>(
    class: &str,
    what: &str,
    v: &Bound<'_, PyAny>,
) -> PyResult<Vec<SVector<f64, N>>> {
    let a = v
        .cast::<PyArray2<f64>>()
        .map_err(|_| bad_state(class, format!("`{what}` is not a 2-D float64 array")))?;
    if a.shape()[1] != N {
        return Err(bad_state(
            class,
            format!("`{what}` has {} columns, expected {N}", a.shape()[1]),
        ));
    }
    let r = a.readonly();
    let view = r.as_array();
    Ok(view
        .rows()
        .into_iter()
        .map(|row| SVector::<f64, N>::from_iterator(row.iter().copied()))
        .collect())
}

/// Check that every length in `lens` equals `n`.
pub fn same_length(class: &str, n: usize, lens: &[(&str, usize)]) -> PyResult<()> {
    for (what, len) in lens {
        if *len != n {
            return Err(bad_state(
                class,
                format!("`{what}` has {len} entries, expected {n}"),
            ));
        }
    }
    Ok(())
}

/// Every reason the supervision gives, for reading a name back.
const LOSS_REASONS: [quad_ctrl::sim::LossReason; 6] = {
    use quad_ctrl::sim::LossReason::*;
    [NonFinite, Singular, Tilt, Rate, PositionError, Diverging]
};

/// Fails to compile when `LossReason` gains a variant that [`LOSS_REASONS`] misses.
#[allow(dead_code)]
fn loss_reasons_listed(r: quad_ctrl::sim::LossReason) {
    use quad_ctrl::sim::LossReason::*;
    match r {
        NonFinite | Singular | Tilt | Rate | PositionError | Diverging => {}
    }
}

/// The supervision's reason named `name` ([`quad_ctrl::sim::LossReason::as_str`]).
pub fn loss_reason(class: &str, name: &str) -> PyResult<quad_ctrl::sim::LossReason> {
    LOSS_REASONS
        .into_iter()
        .find(|r| r.as_str() == name)
        .ok_or_else(|| bad_state(class, format!("unknown loss reason '{name}'")))
}

/// A nested tuple part `what` of exactly `len` items.
pub fn parts_of<'py>(
    class: &str,
    what: &str,
    v: &Bound<'py, PyAny>,
    len: usize,
) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let t = v
        .cast::<PyTuple>()
        .map_err(|_| bad_state(class, format!("`{what}` is not a tuple")))?;
    if t.len() != len {
        return Err(bad_state(
            class,
            format!("`{what}` has {} parts, expected {len}", t.len()),
        ));
    }
    Ok(t.iter().collect())
}
