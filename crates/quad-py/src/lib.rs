//! Python bindings of quadrs: the extension module `quadrs._quadrs`, re-exported by
//! the pure-Python package `quadrs` (crates/quad-py/python/quadrs).
//!
//! Layout: [`convert`] is the only numpy <-> nalgebra layer, [`errors`] the exception
//! tree and the only Rust-error -> Python-exception mapping, [`interrupt`] the only way
//! long work runs (interruptible, panics stopped); controllers are built only by
//! `quad_ctrl::factory`. [`model`], [`params`], [`sim`], [`controllers`] and [`studies`]
//! are thin wrappers; [`pickle`] is how their results cross processes, and
//! `quadrs._sweep` (Python) how a sweep runs on a Dask cluster.

pub mod controllers;
pub mod convert;
pub mod envelope;
pub mod errors;
pub mod interrupt;
pub mod model;
pub mod params;
pub mod pickle;
pub mod sim;
pub mod studies;

use pyo3::prelude::*;

/// The extension module.
#[pymodule]
fn _quadrs(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // Load numpy's C API now: loaded lazily, its first use after a pending Ctrl-C would
    // fail inside the import.
    let _ = numpy::PyArray1::<f64>::zeros(m.py(), 0, false);
    errors::register(m)?;
    m.add_class::<params::PyParams>()?;
    m.add_class::<sim::PySimResult>()?;
    m.add_function(wrap_pyfunction!(model::dynamics, m)?)?;
    m.add_function(wrap_pyfunction!(model::rk4_step, m)?)?;
    m.add_function(wrap_pyfunction!(model::figure8, m)?)?;
    m.add_function(wrap_pyfunction!(model::linearize_hover, m)?)?;
    m.add_function(wrap_pyfunction!(model::discretize_py, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate_many, m)?)?;
    m.add_function(wrap_pyfunction!(available_controllers, m)?)?;
    m.add_class::<controllers::PyLqr>()?;
    m.add_class::<controllers::PyNdi>()?;
    m.add_class::<controllers::PyAndi>()?;
    m.add_class::<controllers::PyMpc>()?;
    m.add_class::<controllers::PyWindUkf>()?;
    m.add_function(wrap_pyfunction!(studies::observability_rank, m)?)?;
    m.add_class::<studies::PyBoundResult>()?;
    m.add_function(wrap_pyfunction!(studies::ultimate_bound, m)?)?;
    m.add_class::<envelope::PyEnvelopeResult>()?;
    m.add_function(wrap_pyfunction!(envelope::envelope_py, m)?)?;
    // private (a task of a distributed study): an attribute, not in `__all__`
    m.setattr(
        "_envelope_part",
        wrap_pyfunction!(envelope::envelope_part_py, m)?,
    )?;
    Ok(())
}

/// Names of the controllers quadrs can run (for `simulate`).
#[pyfunction]
fn available_controllers() -> Vec<&'static str> {
    quad_ctrl::factory::CONTROLLERS.to_vec()
}
