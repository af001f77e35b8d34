//! A generic, allocation-free unscented Kalman filter (report ch. 6.2.1).
//!
//! The filter is generic over the state size `N` (const generic of [`Ukf`]) and
//! over the measurement size `M` (const generic of [`Ukf::update`]), so one filter
//! can fuse several sensors of different sizes at different rates. Everything lives
//! in nalgebra static storage; [`Ukf::predict`] and [`Ukf::update`] never touch the
//! heap.
//!
//! # Sigma points (eq. 6.3-6.4)
//! Stable Rust cannot name `SMatrix<f64, N, {2N+1}>` for a generic `N`, so the
//! `2N + 1` sigma points are stored as a centre plus two `N x N` matrices, one point
//! per column ([`SigmaSet`]):
//! ```text
//! X_0    = mu
//! X_+i   = mu + c L e_i,    X_-i = mu - c L e_i,    i = 1..N,    P = L L^T
//! ```
//! with spread `c` and weights set by [`SigmaPoints`]:
//! * [`SigmaPoints::Kappa`], the report's form (Julier & Uhlmann): `c = sqrt(N + kappa)`,
//!   `W_0 = kappa / (N + kappa)`, `W_i = 1 / (2 (N + kappa))`, the same weights for
//!   the mean and the covariance.
//! * [`SigmaPoints::Scaled`] (Julier 2002, Wan & van der Merwe 2000):
//!   `lambda = alpha^2 (N + kappa) - N`, `c = sqrt(N + lambda)`,
//!   `Wm_0 = lambda / (N + lambda)`, `Wc_0 = Wm_0 + 1 - alpha^2 + beta`,
//!   `W_i = 1 / (2 (N + lambda))`.
//!
//! # Steps
//! * predict (eq. 6.6-6.8): sample from `(x, P)`, propagate each point through the
//!   [`ProcessModel`], weighted mean and covariance, plus the additive process
//!   noise `Q` (per step).
//! * update (eq. 6.9-6.15): re-sample from the prediction, map each point through
//!   the [`MeasurementModel`], `S = Var(h) + R`, `T = Cov(X, h)`, `K = T S^-1`
//!   through the Cholesky factor `S = Ls Ls^T` (no explicit inverse):
//!   `G = Ls^-1 T^T`, `x += G^T Ls^-1 (y - y_hat)`, `P -= G^T G` (that is
//!   `K T^T = K S K^T` of eq. 6.15, symmetric by construction), then explicit
//!   symmetrization `P = (P + P^T) / 2` after every predict and update.
//!   A model that declares itself linear ([`MeasurementModel::linear_map`]) gets the
//!   same update from the closed-form moments, without sigma points.
//!
//! # Square root and factor order
//! The points lie along the columns of a square root `S` of `P` (`S S^T = P`): by
//! default the lower Cholesky factor. [`Ukf::with_factor_order`] factors `P` with
//! its variables taken in another order (then `S` is a row-permuted triangular
//! factor). Any square root gives the same first two moments; the order decides
//! which points differ from the centre in which variables, which a
//! [`ProcessModel::propagate_set`] can exploit (the wind UKF does).
//!
//! # Covariance recovery
//! Sampling needs the Cholesky factor of `P`. When `P` is not numerically positive
//! definite (round-off, negative weights, a bad model), the filter
//! 1. symmetrizes `P`,
//! 2. adds a diagonal jitter `eps * s` with `s = max(trace(P) / N, 1e-300)` and
//!    `eps = 1e-12, 1e-10, ..., 1e-2` (6 attempts, each from the symmetrized `P`),
//! 3. and if none factors, or `P` holds non-finite entries, resets `P` to the
//!    fallback covariance (the initial covariance given to [`Ukf::new`], or the
//!    one given to [`Ukf::reset`]).
//!
//! Each repaired factorization counts once in [`Ukf::recoveries`]; resets are also
//! counted in [`Ukf::resets`]. A repair is not an error: the step then proceeds
//! with the repaired `P`.
//!
//! # Errors
//! Non-finite inputs or measurements (and non-finite outputs of a user's
//! measurement model) give [`CtrlError::NonFiniteObservation`]; a bad `dt` gives
//! [`CtrlError::InvalidSetting`]; a non-finite propagated sigma point, an innovation
//! covariance that is not positive definite (possible only with negative weights)
//! or a non-finite result gives [`CtrlError::Numerical`]. In every error case the filter state
//! (mean, covariance, counters) is left exactly as it was.
//!
//! # Files
//! One concept per file: `model.rs` the two model traits, `covariance.rs` the validated
//! [`Covariance`], `sigma.rs` the sigma points, their weights and the unscented
//! transform, `recovery.rs` the factorization with its recovery, `filter.rs` the
//! [`Ukf`] and its predict and update steps.

// Named by the documentation above.
#[cfg(doc)]
use crate::error::CtrlError;

mod covariance;
mod filter;
mod model;
mod recovery;
mod sigma;

pub use covariance::Covariance;
pub use filter::Ukf;
pub use model::{MeasurementModel, ProcessModel};
pub use sigma::{
    map_set, sigma_points, unscented_transform, SigmaPoints, SigmaSet, Transformed, Weights,
};
