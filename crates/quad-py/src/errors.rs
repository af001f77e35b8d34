//! The exception tree of quadrs and the one mapping of Rust errors onto it.
//!
//! ```text
//! QuadrsError(Exception)
//! ├── ConfigError(QuadrsError, ValueError)       bad input or setting: NaN/inf, out of range,
//! │   │                                          unknown name or option, wrong type
//! │   ├── DimensionError(ConfigError)            an array of the wrong shape
//! │   └── SizeLimitError(ConfigError, MemoryError)  a size from the input over a stated limit
//! ├── SolverError(QuadrsError, RuntimeError)     a numerical computation failed on valid input
//! │                                              (Riccati, Lyapunov, QP setup, a diverged sweep)
//! └── InternalError(QuadrsError, RuntimeError)   a Rust panic stopped at the boundary (a bug)
//! ```
//!
//! Ctrl-C during a long call raises the built-in `KeyboardInterrupt`. Existing
//! `except ValueError` / `except RuntimeError` code keeps working: every input error is a
//! `ValueError`, every run-time failure a `RuntimeError`.

use pyo3::exceptions::{PyException, PyMemoryError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};
use pyo3::PyErr;
use quad_ctrl::factory::FactoryError;
use quad_ctrl::CtrlError;
use quad_dyn::DynError;

/// The exception classes of the tree.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `QuadrsError`.
    Base,
    /// `ConfigError`.
    Config,
    /// `DimensionError`.
    Dimension,
    /// `SizeLimitError`.
    SizeLimit,
    /// `SolverError`.
    Solver,
    /// `InternalError`.
    Internal,
}

impl Kind {
    /// Every class, parents before children.
    pub const ALL: [Self; 6] = [
        Self::Base,
        Self::Config,
        Self::Dimension,
        Self::SizeLimit,
        Self::Solver,
        Self::Internal,
    ];

    /// The class name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Base => "QuadrsError",
            Self::Config => "ConfigError",
            Self::Dimension => "DimensionError",
            Self::SizeLimit => "SizeLimitError",
            Self::Solver => "SolverError",
            Self::Internal => "InternalError",
        }
    }

    fn doc(self) -> &'static str {
        match self {
            Self::Base => "Base class of every quadrs error.",
            Self::Config => {
                "Bad input or setting (NaN/inf, out of range, unknown name or option, wrong \
                 type); also a ValueError."
            }
            Self::Dimension => "An array argument of the wrong shape; a ConfigError.",
            Self::SizeLimit => {
                "A size taken from the input (a log, a sweep, a worker count) over a stated \
                 limit, refused before allocating; a ConfigError and a MemoryError."
            }
            Self::Solver => {
                "A numerical computation failed on valid input (Riccati, Lyapunov, QP \
                 setup, a diverged sweep); also a RuntimeError."
            }
            Self::Internal => {
                "A Rust panic stopped at the boundary: a bug in quadrs, please report it; \
                 also a RuntimeError."
            }
        }
    }

    fn bases<'py>(self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let t = |k: Kind| class(py, k);
        match self {
            Self::Base => PyTuple::new(py, [py.get_type::<PyException>()]),
            Self::Config => PyTuple::new(py, [t(Self::Base)?, py.get_type::<PyValueError>()]),
            Self::Dimension => PyTuple::new(py, [t(Self::Config)?]),
            Self::SizeLimit => PyTuple::new(py, [t(Self::Config)?, py.get_type::<PyMemoryError>()]),
            Self::Solver | Self::Internal => {
                PyTuple::new(py, [t(Self::Base)?, py.get_type::<PyRuntimeError>()])
            }
        }
    }

    fn cell(self) -> &'static PyOnceLock<Py<PyType>> {
        static CELLS: [PyOnceLock<Py<PyType>>; 6] = [
            PyOnceLock::new(),
            PyOnceLock::new(),
            PyOnceLock::new(),
            PyOnceLock::new(),
            PyOnceLock::new(),
            PyOnceLock::new(),
        ];
        &CELLS[self as usize]
    }
}

/// The Python class of `kind`, created once (`type(name, bases, {...})`, module `quadrs`).
pub fn class(py: Python<'_>, kind: Kind) -> PyResult<Bound<'_, PyType>> {
    let t = kind
        .cell()
        .get_or_try_init(py, || -> PyResult<Py<PyType>> {
            let ns = PyDict::new(py);
            ns.set_item("__module__", "quadrs")?;
            ns.set_item("__doc__", kind.doc())?;
            let ty = py
                .get_type::<PyType>()
                .call1((kind.name(), kind.bases(py)?, ns))?;
            Ok(ty.cast_into::<PyType>()?.unbind())
        })?;
    Ok(t.bind(py).clone())
}

/// An exception of class `kind` with message `msg` (falls back to the built-in parent if
/// the class cannot be created, which only an exhausted interpreter does).
pub fn error(kind: Kind, msg: impl Into<String>) -> PyErr {
    let msg = msg.into();
    Python::attach(|py| match class(py, kind) {
        Ok(ty) => PyErr::from_type(ty, msg),
        Err(_) => match kind {
            Kind::Solver | Kind::Internal => PyRuntimeError::new_err(msg),
            Kind::SizeLimit => PyMemoryError::new_err(msg),
            _ => PyValueError::new_err(msg),
        },
    })
}

/// A `ConfigError` (a `ValueError`) with the given message.
pub fn value_error(msg: impl Into<String>) -> PyErr {
    error(Kind::Config, msg)
}

/// A `DimensionError` (a `ConfigError`) with the given message.
pub fn dimension_error(msg: impl Into<String>) -> PyErr {
    error(Kind::Dimension, msg)
}

/// A `SizeLimitError` (a `ConfigError` and `MemoryError`) with the given message.
pub fn size_error(msg: impl Into<String>) -> PyErr {
    error(Kind::SizeLimit, msg)
}

/// An `InternalError` (a `RuntimeError`) with the given message.
pub fn internal_error(msg: impl Into<String>) -> PyErr {
    error(Kind::Internal, msg)
}

/// Python exception for a model error (always bad input).
pub fn dyn_error(e: DynError) -> PyErr {
    value_error(e.to_string())
}

/// Python exception for a controller / scenario error.
pub fn ctrl_error(e: CtrlError) -> PyErr {
    match e {
        CtrlError::Dyn(d) => dyn_error(d),
        CtrlError::InvalidSetting { .. } | CtrlError::NonFiniteObservation { .. } => {
            value_error(e.to_string())
        }
        CtrlError::TooLarge { .. } => size_error(e.to_string()),
        CtrlError::Interrupted => pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted"),
        CtrlError::Numerical { .. } | CtrlError::SolverSetup(_) => {
            error(Kind::Solver, e.to_string())
        }
    }
}

/// Python exception for a controller-factory error.
pub fn factory_error(e: FactoryError) -> PyErr {
    match e {
        FactoryError::Ctrl(c) => ctrl_error(c),
        other => value_error(other.to_string()),
    }
}

/// `?`-friendly conversion of the crates' results into `PyResult`.
pub trait IntoPyResult<T> {
    /// Map the error with the functions of this module.
    fn py(self) -> PyResult<T>;
}

impl<T> IntoPyResult<T> for Result<T, DynError> {
    fn py(self) -> PyResult<T> {
        self.map_err(dyn_error)
    }
}

impl<T> IntoPyResult<T> for Result<T, CtrlError> {
    fn py(self) -> PyResult<T> {
        self.map_err(ctrl_error)
    }
}

impl<T> IntoPyResult<T> for Result<T, FactoryError> {
    fn py(self) -> PyResult<T> {
        self.map_err(factory_error)
    }
}

/// Register the exception classes on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    for k in Kind::ALL {
        m.add(k.name(), class(m.py(), k)?)?;
    }
    Ok(())
}
