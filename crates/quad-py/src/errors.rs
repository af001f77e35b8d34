//! Mapping of the Rust error types onto Python exceptions, in one place.
//!
//! * Bad input of any kind (wrong shape, NaN/inf, out-of-range setting, unknown
//!   name, invalid parameter) -> `ValueError`, with a message naming the argument.
//! * A numerical computation that failed on valid input (Riccati/Lyapunov without a
//!   stabilizing solution, QP solver setup) -> `RuntimeError`.
//!
//! Nothing panics across the boundary: every fallible call of the bindings returns
//! one of these.

use crate::factory::FactoryError;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::PyErr;
use quad_ctrl::CtrlError;
use quad_dyn::DynError;

/// A `ValueError` with the given message.
pub fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// Python exception for a model error (always bad input).
pub fn dyn_error(e: DynError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Python exception for a controller / scenario error.
pub fn ctrl_error(e: CtrlError) -> PyErr {
    match e {
        CtrlError::Dyn(d) => dyn_error(d),
        CtrlError::InvalidSetting { .. } | CtrlError::NonFiniteObservation { .. } => {
            PyValueError::new_err(e.to_string())
        }
        CtrlError::Numerical { .. } | CtrlError::SolverSetup(_) => {
            PyRuntimeError::new_err(e.to_string())
        }
    }
}

/// Python exception for a controller-factory error.
pub fn factory_error(e: FactoryError) -> PyErr {
    match e {
        FactoryError::Ctrl(c) => ctrl_error(c),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// `?`-friendly conversion of the crates' results into `PyResult`.
pub trait IntoPyResult<T> {
    /// Map the error with the functions of this module.
    fn py(self) -> pyo3::PyResult<T>;
}

impl<T> IntoPyResult<T> for Result<T, DynError> {
    fn py(self) -> pyo3::PyResult<T> {
        self.map_err(dyn_error)
    }
}

impl<T> IntoPyResult<T> for Result<T, CtrlError> {
    fn py(self) -> pyo3::PyResult<T> {
        self.map_err(ctrl_error)
    }
}

impl<T> IntoPyResult<T> for Result<T, FactoryError> {
    fn py(self) -> pyo3::PyResult<T> {
        self.map_err(factory_error)
    }
}
