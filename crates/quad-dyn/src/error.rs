//! Errors of the model crate.

/// Everything that can go wrong when building or using the model.
///
/// Payloads are `&'static str` names and plain numbers so that the type is
/// `Copy` and can be returned from real-time code without allocating.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum DynError {
    /// A physical parameter is non-finite or outside its valid range.
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParam {
        /// Parameter name as in [`crate::Params`].
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// What the value must satisfy.
        reason: &'static str,
    },
    /// An input vector holds NaN or infinity.
    #[error("`{name}` contains a non-finite value")]
    NonFinite {
        /// Argument name.
        name: &'static str,
    },
    /// A scalar argument is outside its valid range (e.g. a non-positive time step).
    #[error("invalid argument `{name}` = {value}: {reason}")]
    InvalidArgument {
        /// Argument name.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// What the value must satisfy.
        reason: &'static str,
    },
}

/// Check that every entry of a slice is finite.
pub(crate) fn check_finite(name: &'static str, v: &[f64]) -> Result<(), DynError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(DynError::NonFinite { name })
    }
}

/// Check that a scalar is finite and strictly positive.
pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<(), DynError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(DynError::InvalidArgument {
            name,
            value,
            reason: "must be finite and > 0",
        })
    }
}
