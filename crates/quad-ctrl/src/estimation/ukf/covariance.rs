//! [`Covariance`]: a validated covariance (finite, symmetric, positive definite).

use crate::error::CtrlError;
use nalgebra::{SMatrix, SVector};

/// A validated covariance: finite, symmetric (to 1e-9 relative) and positive definite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Covariance<const K: usize>(SMatrix<f64, K, K>);

impl<const K: usize> Covariance<K> {
    /// Check and wrap `m` (exactly symmetrized after the check).
    pub fn new(m: SMatrix<f64, K, K>) -> Result<Self, CtrlError> {
        let bad = |reason| CtrlError::InvalidSetting {
            name: "covariance",
            reason,
        };
        if !m.iter().all(|v| v.is_finite()) {
            return Err(bad("must be finite"));
        }
        let scale = m.amax().max(f64::MIN_POSITIVE);
        if (m - m.transpose()).amax() > 1e-9 * scale {
            return Err(bad("must be symmetric"));
        }
        let sym = (m + m.transpose()) * 0.5;
        if sym.cholesky().is_none() {
            return Err(bad("must be positive definite"));
        }
        Ok(Self(sym))
    }

    /// Diagonal covariance from standard deviations (each finite and > 0).
    pub fn from_sigmas(sigmas: &SVector<f64, K>) -> Result<Self, CtrlError> {
        if !sigmas.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(CtrlError::InvalidSetting {
                name: "covariance",
                reason: "every standard deviation must be finite and > 0",
            });
        }
        Self::new(SMatrix::from_diagonal(&sigmas.component_mul(sigmas)))
    }

    /// The matrix.
    #[inline]
    pub fn matrix(&self) -> &SMatrix<f64, K, K> {
        &self.0
    }

    /// `k * self`, for a finite `k > 0`.
    pub fn scaled(&self, k: f64) -> Result<Self, CtrlError> {
        if !(k.is_finite() && k > 0.0) {
            return Err(CtrlError::InvalidSetting {
                name: "covariance scale",
                reason: "must be finite and > 0",
            });
        }
        Ok(Self(self.0 * k))
    }
}
