//! Python bindings of quadrs: the extension module `quadrs._quadrs`, re-exported by
//! the pure-Python package `quadrs` (crates/quad-py/python/quadrs).
//!
//! Layout: [`convert`] is the only numpy <-> nalgebra layer, [`errors`] the only
//! Rust-error -> Python-exception mapping, [`factory`] the only place where controller
//! names become controllers; [`model`], [`params`] and [`sim`] are thin wrappers.

pub mod controllers;
pub mod convert;
pub mod errors;
pub mod factory;
pub mod model;
pub mod params;
pub mod sim;

use pyo3::prelude::*;

/// The extension module.
#[pymodule]
fn _quadrs(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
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
    m.add_function(wrap_pyfunction!(controllers::observability_rank, m)?)?;
    m.add_class::<controllers::PyBoundResult>()?;
    m.add_function(wrap_pyfunction!(controllers::ultimate_bound, m)?)?;
    Ok(())
}

/// Names of the controllers this build of quadrs can run (for `simulate`).
#[pyfunction]
fn available_controllers() -> Vec<&'static str> {
    factory::AVAILABLE.to_vec()
}
