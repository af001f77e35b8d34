//! What the filter is given: a [`ProcessModel`] and a [`MeasurementModel`].

use super::sigma::{map_set, SigmaSet};
use nalgebra::{SMatrix, SVector};

/// A process model `x_{k+1} = f(x_k, u_k, dt)` (eq. 6.1, without the noise).
pub trait ProcessModel<const N: usize> {
    /// The input held over the step (rotor thrusts, a control vector, `()` ...).
    type Input;

    /// Propagate state `x` over `dt` seconds with input `u` held.
    fn propagate(&self, x: &SVector<f64, N>, u: &Self::Input, dt: f64) -> SVector<f64, N>;

    /// Whether `u` is usable (default: always). Non-finite inputs are rejected by the
    /// filter before anything is computed when this returns `false`; in any case a
    /// non-finite propagated point is rejected after.
    fn input_is_finite(&self, _u: &Self::Input) -> bool {
        true
    }

    /// Propagate a whole sigma-point set (default: [`ProcessModel::propagate`] on
    /// every point). Override to exploit structure, e.g. points that differ from the
    /// centre only in directions where the model is linear; the result must equal
    /// the default to rounding.
    fn propagate_set(&self, xs: &SigmaSet<N, N>, u: &Self::Input, dt: f64) -> SigmaSet<N, N> {
        map_set(xs, |x| self.propagate(x, u, dt))
    }
}

/// A measurement model `y = h(x)` (eq. 6.2, without the noise).
pub trait MeasurementModel<const N: usize, const M: usize> {
    /// Predicted measurement of state `x`.
    fn measure(&self, x: &SVector<f64, N>) -> SVector<f64, M>;

    /// `Some(H)` if the model is exactly linear, `h(x) = H x` (default `None`). For a
    /// linear model the unscented update equals the Kalman update
    /// (`y_hat = H x`, `S = H P H^T + R`, `T = P H^T`), so the filter then skips the
    /// sigma points; the result is the same to rounding (tested), only cheaper.
    fn linear_map(&self) -> Option<SMatrix<f64, M, N>> {
        None
    }
}
