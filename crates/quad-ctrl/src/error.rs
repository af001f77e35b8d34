//! Errors of the control crate.

use quad_dyn::DynError;

/// Everything that can go wrong when building or stepping a controller or estimator.
///
/// Setup variants may carry messages; the variants returned from `step` carry only
/// `&'static str` payloads and never allocate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CtrlError {
    /// An error from the model crate (invalid parameters, non-finite argument).
    #[error(transparent)]
    Dyn(#[from] DynError),
    /// A setting is out of its valid range.
    #[error("invalid setting `{name}`: {reason}")]
    InvalidSetting {
        /// Setting name.
        name: &'static str,
        /// What it must satisfy.
        reason: &'static str,
    },
    /// An observation (state or measurement) fed to a controller holds NaN or infinity.
    #[error("non-finite {what} given to the controller")]
    NonFiniteObservation {
        /// Which observation (`"state"`, `"measurement"`, `"input"`).
        what: &'static str,
    },
    /// A matrix equation (Riccati, Lyapunov) has no stabilizing solution or did not converge.
    #[error("{what} failed: {reason}")]
    Numerical {
        /// Which computation.
        what: &'static str,
        /// Why.
        reason: &'static str,
    },
    /// The QP solver could not be set up (message from the solver).
    #[error("QP solver setup failed: {0}")]
    SolverSetup(String),
    /// A request would allocate more memory than the stated limit (checked before
    /// allocating; see [`crate::sim::log::MAX_LOG_BYTES`]).
    #[error("{what} would need {bytes} bytes, over the limit of {limit} bytes")]
    TooLarge {
        /// What was too large, naming the argument (for example "the log of `duration`").
        what: &'static str,
        /// Bytes the request needs.
        bytes: u128,
        /// The limit (bytes).
        limit: u128,
    },
    /// The run was cancelled from another thread ([`crate::sim::Cancel`]), for example
    /// by Ctrl-C in Python.
    #[error("interrupted")]
    Interrupted,
}

/// Fail with [`CtrlError::NonFiniteObservation`] unless every entry is finite.
#[inline]
pub(crate) fn check_obs(what: &'static str, v: &[f64]) -> Result<(), CtrlError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(CtrlError::NonFiniteObservation { what })
    }
}
