//! Controller and estimator objects stepped from Python: `Lqr`, `Ndi`, `Andi`, `Mpc`,
//! `WindUkf`.
//!
//! Each class wraps the Rust type. Its settings come from the one factory
//! ([`quad_ctrl::factory::ControllerSpec::parse`]), the same option parsing as
//! `simulate`, so a keyword means the same thing in both; the constructor arguments
//! (`dt`, `reference`, `params`) make the [`Setup`] the defaults are taken from.
//!
//! One class per file (`lqr.rs`, `ndi.rs`, `andi.rs`, `mpc.rs`, `wind_ukf.rs`); this
//! file holds what they share: the setup and settings from the factory, argument
//! checks, and why none of them pickles.

mod andi;
mod lqr;
mod mpc;
mod ndi;
mod wind_ukf;

pub use andi::PyAndi;
pub use lqr::PyLqr;
pub use mpc::{step_is_long, step_work, PyMpc, INLINE_STEP_WORK};
pub use ndi::PyNdi;
pub use wind_ukf::PyWindUkf;

use crate::convert::{finite, positive, rows, vec_to_py, vector};
use crate::errors::IntoPyResult;
use crate::params::PyParams;
use crate::sim::reference_arg;
use numpy::PyArray1;
use pyo3::prelude::*;
use quad_ctrl::factory::{ControllerKind, ControllerSpec, Options, Setup};
use quad_ctrl::{Controller, Observation};
use quad_dyn::{AnyReference, Input, State, NX};

fn parse_reference(v: Option<&Bound<'_, PyAny>>) -> PyResult<AnyReference> {
    match v {
        Some(v) if !v.is_none() => reference_arg(v),
        _ => Ok(AnyReference::default()),
    }
}

/// The setup of a stepped controller: S1's limits, sensors and vz requirement, with
/// the constructor's control period, reference and parameters.
fn setup(
    dt: f64,
    reference: Option<&Bound<'_, PyAny>>,
    params: Option<PyRef<'_, PyParams>>,
) -> PyResult<Setup> {
    Ok(Setup {
        params: PyParams::or_default(params),
        dt: positive("dt", dt)?,
        reference: parse_reference(reference)?,
        ..Setup::default()
    })
}

/// The settings of `kind` for `setup` with `options`, through the factory.
fn spec(kind: ControllerKind, setup: &Setup, options: Options) -> PyResult<ControllerSpec> {
    let s = ControllerSpec::parse(kind, setup, options).py()?;
    s.validate().py()?;
    Ok(s)
}

fn rows_arg(obj: &Bound<'_, PyAny>, capacity: usize) -> PyResult<Vec<[f64; 7]>> {
    rows::<7>("rows", obj, capacity)
}

fn time(t: f64) -> PyResult<f64> {
    finite("t", t)
}

/// `control(x, t)` of a controller that uses the true state (LQR, NDI).
fn control_true_state<'py, C: Controller>(
    py: Python<'py>,
    c: &mut C,
    x: &Bound<'py, PyAny>,
    t: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let x: State = vector::<NX>("x", x)?;
    let t = time(t)?;
    // LQR and NDI read only the state; the last input is not used.
    let obs = Observation::perfect(x, Input::zeros());
    let u = c.step(t, &obs).py()?;
    Ok(vec_to_py(py, &u))
}

/// The error of pickling a controller or filter object: its state (filters, integrators,
/// setpoints, the MPC's warm start) is the point of the object and no copy of it is kept
/// in a form that can be rebuilt, so a pickle would silently become a fresh object.
fn not_picklable(class: &str) -> PyErr {
    pyo3::exceptions::PyTypeError::new_err(format!(
        "cannot pickle quadrs.{class}: it holds the state of a run (filters, integrators, \
         setpoints) that a copy would lose. Send what builds it instead (its constructor \
         arguments, or a simulate_many configuration such as {{'controller': 'lqr'}}) and \
         build it where it runs"
    ))
}
