//! Fixed-step classical Runge–Kutta (RK4) for the plant.
//!
//! The input `u` and the external force are held constant over one step
//! (zero-order hold at the plant step, default 1 ms). Everything lives on the
//! stack: one step performs no heap allocation.

use crate::model::Quadrotor;
use crate::state::{Input, State};
use nalgebra::Vector3;

/// Default plant integration step (s).
pub const DEFAULT_PLANT_DT: f64 = 1e-3;

/// Advance `x` by one RK4 step of length `dt` (s).
#[inline]
pub fn rk4_step(model: &Quadrotor, x: &State, u: &Input, f_ext: &Vector3<f64>, dt: f64) -> State {
    let k1 = model.derivative(x, u, f_ext);
    let k2 = model.derivative(&(x + k1 * (0.5 * dt)), u, f_ext);
    let k3 = model.derivative(&(x + k2 * (0.5 * dt)), u, f_ext);
    let k4 = model.derivative(&(x + k3 * dt), u, f_ext);
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
}

/// Generic RK4 step for any right-hand side `f(x)` on a static vector; used by
/// the estimators' process models and by tests.
#[inline]
pub fn rk4_generic<const N: usize>(
    f: impl Fn(&nalgebra::SVector<f64, N>) -> nalgebra::SVector<f64, N>,
    x: &nalgebra::SVector<f64, N>,
    dt: f64,
) -> nalgebra::SVector<f64, N> {
    let k1 = f(x);
    let k2 = f(&(x + k1 * (0.5 * dt)));
    let k3 = f(&(x + k2 * (0.5 * dt)));
    let k4 = f(&(x + k3 * dt));
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
}
