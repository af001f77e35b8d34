//! Linearization about hover and zero-order-hold discretization.

#[cfg(feature = "alloc")]
use crate::error::{check_finite, check_positive, DynError};
#[cfg(not(feature = "std"))]
use crate::math::Float as _;
use crate::model::Quadrotor;
use crate::state::{Input, MatA, MatB, State, IDX_EUL, IDX_RATE, IDX_VEL, NU, NX};
use nalgebra::{SMatrix, Vector3};

/// Continuous-time Jacobians `A = df/dx`, `B = df/du` (12x12, 12x4) of the model at
/// hover (zero velocity, zero roll, pitch and rates, rotors at `m g / 4`) with yaw
/// `yaw` (rad). Analytic; tested against finite differences.
///
/// ```text
/// d vel/d vel      = -A_drag / m I
/// d vel/d phi      = g [ sin psi, -cos psi, 0 ]^T
/// d vel/d theta    = g [ cos psi,  sin psi, 0 ]^T
/// d vel/d u_k      = [0, 0, 1/m]^T
/// d rates/d u      = I^{-1} G_eta   (W = I at zero roll and pitch)
/// ```
pub fn linearize_hover(model: &Quadrotor, yaw: f64) -> (MatA, MatB) {
    let p = model.params();
    let mut a = MatA::zeros();
    for i in 0..3 {
        a[(i, IDX_VEL + i)] = 1.0;
        a[(IDX_VEL + i, IDX_VEL + i)] = -p.drag / p.mass;
        a[(IDX_EUL + i, IDX_RATE + i)] = 1.0;
    }
    let (sp, cp) = yaw.sin_cos();
    a[(IDX_VEL, IDX_EUL)] = p.g * sp;
    a[(IDX_VEL + 1, IDX_EUL)] = -p.g * cp;
    a[(IDX_VEL, IDX_EUL + 1)] = p.g * cp;
    a[(IDX_VEL + 1, IDX_EUL + 1)] = p.g * sp;
    let mut b = MatB::zeros();
    let inv_i = Vector3::new(1.0 / p.ix, 1.0 / p.iy, 1.0 / p.iz);
    let mix = &model.mixer().matrix;
    for k in 0..NU {
        b[(IDX_VEL + 2, k)] = 1.0 / p.mass;
        for i in 0..3 {
            b[(IDX_RATE + i, k)] = inv_i[i] * mix[(1 + i, k)];
        }
    }
    (a, b)
}

/// Jacobians of `x' = f(x) + g(x) u + F/m` at any point by central finite
/// differences with step `h` (relative to `max(1, |x_i|)`). For analysis
/// (observability, tests), not for the hot path.
pub fn jacobians_fd(
    model: &Quadrotor,
    x: &State,
    u: &Input,
    f_ext: &Vector3<f64>,
    h: f64,
) -> (MatA, MatB) {
    let mut a = MatA::zeros();
    for j in 0..NX {
        let step = h * x[j].abs().max(1.0);
        let mut xp = *x;
        let mut xm = *x;
        xp[j] += step;
        xm[j] -= step;
        let d = (model.derivative(&xp, u, f_ext) - model.derivative(&xm, u, f_ext)) / (2.0 * step);
        a.set_column(j, &d);
    }
    let mut b = MatB::zeros();
    for j in 0..NU {
        let step = h * u[j].abs().max(1.0);
        let mut up = *u;
        let mut um = *u;
        up[j] += step;
        um[j] -= step;
        let d = (model.derivative(x, &up, f_ext) - model.derivative(x, &um, f_ext)) / (2.0 * step);
        b.set_column(j, &d);
    }
    (a, b)
}

/// Matrix exponential of a square static matrix by scaling and squaring with a
/// degree-12 Taylor series (accurate to machine precision once the scaled norm
/// is at most 0.5; the squaring count adapts to the norm).
pub fn expm<const N: usize>(m: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    let norm = m.abs().row_sum().max();
    let mut squarings = 0u32;
    let mut scale = 1.0;
    while norm * scale > 0.5 && squarings < 64 {
        scale *= 0.5;
        squarings += 1;
    }
    let s = m * scale;
    let mut term = SMatrix::<f64, N, N>::identity();
    let mut sum = term;
    for k in 1..=12 {
        term = term * s / (k as f64);
        sum += term;
    }
    for _ in 0..squarings {
        sum = sum * sum;
    }
    sum
}

#[cfg(feature = "alloc")]
/// Zero-order-hold discretization at step `dt` (s): `Ad = e^{A dt}`,
/// `Bd = int_0^dt e^{A s} ds B`, computed as one exponential of the block matrix
/// `[[A, B], [0, 0]] dt`.
pub fn discretize<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    dt: f64,
) -> Result<(SMatrix<f64, N, N>, SMatrix<f64, N, M>), DynError> {
    check_positive("dt", dt)?;
    check_finite("A", a.as_slice())?;
    check_finite("B", b.as_slice())?;
    Ok(discretize_unchecked(a, b, dt))
}

#[cfg(feature = "alloc")]
/// [`discretize`] without argument checks. The block exponential is formed by
/// augmenting with M extra states; done with dynamic storage only at setup.
fn discretize_unchecked<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    dt: f64,
) -> (SMatrix<f64, N, N>, SMatrix<f64, N, M>) {
    // Setup-time code: a dynamic matrix avoids const-generic arithmetic (N + M).
    let n = N + M;
    let mut big = nalgebra::DMatrix::<f64>::zeros(n, n);
    big.view_mut((0, 0), (N, N)).copy_from(&(a * dt));
    big.view_mut((0, N), (N, M)).copy_from(&(b * dt));
    let e = expm_dyn(&big);
    let ad = SMatrix::<f64, N, N>::from_fn(|i, j| e[(i, j)]);
    let bd = SMatrix::<f64, N, M>::from_fn(|i, j| e[(i, N + j)]);
    (ad, bd)
}

#[cfg(feature = "alloc")]
fn expm_dyn(m: &nalgebra::DMatrix<f64>) -> nalgebra::DMatrix<f64> {
    let norm = m.abs().row_sum().max();
    let mut squarings = 0u32;
    let mut scale = 1.0;
    while norm * scale > 0.5 && squarings < 64 {
        scale *= 0.5;
        squarings += 1;
    }
    let s = m * scale;
    let n = m.nrows();
    let mut term = nalgebra::DMatrix::<f64>::identity(n, n);
    let mut sum = term.clone();
    for k in 1..=12 {
        term = &term * &s / (k as f64);
        sum += &term;
    }
    for _ in 0..squarings {
        sum = &sum * &sum;
    }
    sum
}

#[cfg(feature = "alloc")]
/// The hover model discretized at `dt` (s): `(Ad, Bd)`.
pub fn discrete_hover_model(
    model: &Quadrotor,
    yaw: f64,
    dt: f64,
) -> Result<(MatA, MatB), DynError> {
    let (a, b) = linearize_hover(model, yaw);
    discretize(&a, &b, dt)
}
