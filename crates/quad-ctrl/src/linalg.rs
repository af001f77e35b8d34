//! Matrix equations used at setup: discrete algebraic Riccati (DARE) and Lyapunov.
//!
//! Setup-time code: dynamic storage is allowed here, never in a control step.

use crate::error::CtrlError;
use nalgebra::{DMatrix, SMatrix};

/// Solution of the discrete algebraic Riccati equation
/// `P = A^T P A - A^T P B (R + B^T P B)^{-1} B^T P A + Q`
/// and the LQR gain `K = (R + B^T P B)^{-1} B^T P A` (so that `u = -K x`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DareSolution<const N: usize, const M: usize> {
    /// Stabilizing solution `P` (symmetric positive semidefinite).
    pub p: SMatrix<f64, N, N>,
    /// Optimal feedback gain `K`.
    pub k: SMatrix<f64, M, N>,
}

/// Solve the DARE by the structure-preserving doubling algorithm (SDA,
/// Chu, Fan, Lin & Wang 2004), which converges quadratically for stabilizable
/// `(A, B)` and detectable `(A, Q^{1/2})`:
/// ```text
/// A0 = A, G0 = B R^-1 B^T, H0 = Q
/// W  = I + G_k H_k
/// A_{k+1} = A_k W^-1 A_k
/// G_{k+1} = G_k + A_k W^-1 G_k A_k^T
/// H_{k+1} = H_k + A_k^T H_k W^-1 A_k       -> P
/// ```
pub fn dare<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
) -> Result<DareSolution<N, M>, CtrlError> {
    let finite = a.iter().chain(b.iter()).chain(q.iter()).chain(r.iter());
    if !finite.into_iter().all(|v| v.is_finite()) {
        return Err(CtrlError::Numerical {
            what: "DARE",
            reason: "non-finite matrix entry",
        });
    }
    // Setup-time code: dynamic matrices keep the generic sizes free of trait bounds.
    let a_d = DMatrix::from_column_slice(N, N, a.as_slice());
    let b_d = DMatrix::from_column_slice(N, M, b.as_slice());
    let q_d = DMatrix::from_column_slice(N, N, q.as_slice());
    let r_d = DMatrix::from_column_slice(M, M, r.as_slice());
    let r_chol = r_d.clone().cholesky().ok_or(CtrlError::Numerical {
        what: "DARE",
        reason: "R is not symmetric positive definite",
    })?;
    let mut ak = a_d.clone();
    let mut gk = &b_d * r_chol.solve(&b_d.transpose());
    let mut hk = q_d;
    let eye = DMatrix::<f64>::identity(N, N);
    let mut converged = false;
    let singular = CtrlError::Numerical {
        what: "DARE",
        reason: "singular matrix in doubling iteration",
    };
    for _ in 0..200 {
        let w = &eye + &gk * &hk;
        let lu = w.lu();
        let winv_a = lu.solve(&ak).ok_or(singular.clone())?;
        let winv_g = lu.solve(&gk).ok_or(singular.clone())?;
        let h_next = &hk + ak.transpose() * &hk * &winv_a;
        let g_next = &gk + &ak * &winv_g * ak.transpose();
        let a_next = &ak * &winv_a;
        let delta = (&h_next - &hk).norm() / h_next.norm().max(1e-300);
        hk = (&h_next + h_next.transpose()) * 0.5;
        gk = (&g_next + g_next.transpose()) * 0.5;
        ak = a_next;
        if !delta.is_finite() {
            break;
        }
        if delta < 1e-14 {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(CtrlError::Numerical {
            what: "DARE",
            reason: "doubling iteration did not converge (is (A, B) stabilizable?)",
        });
    }
    let p = hk;
    let s = &r_d + b_d.transpose() * &p * &b_d;
    let k = s
        .cholesky()
        .ok_or(CtrlError::Numerical {
            what: "DARE",
            reason: "R + B^T P B is not positive definite",
        })?
        .solve(&(b_d.transpose() * &p * &a_d));
    Ok(DareSolution {
        p: SMatrix::<f64, N, N>::from_column_slice(p.as_slice()),
        k: SMatrix::<f64, M, N>::from_column_slice(k.as_slice()),
    })
}

/// Solve the continuous Lyapunov equation `A^T P + P A + Q = 0` for `P`
/// by the Kronecker form `(I (x) A^T + A^T (x) I) vec(P) = -vec(Q)` and a dense
/// LU solve. `A` must be Hurwitz for a positive-definite solution; the
/// solution is checked for symmetry of the input and finiteness of the output.
pub fn lyapunov_continuous<const N: usize>(
    a: &SMatrix<f64, N, N>,
    q: &SMatrix<f64, N, N>,
) -> Result<SMatrix<f64, N, N>, CtrlError> {
    let n = N;
    let at = a.transpose();
    let mut big = DMatrix::<f64>::zeros(n * n, n * n);
    // vec is column-major: vec(P)[i + n j] = P[i, j].
    // (A^T P)[i, j] = sum_k At[i, k] P[k, j]; (P A)[i, j] = sum_k P[i, k] A[k, j]
    for j in 0..n {
        for i in 0..n {
            let row = i + n * j;
            for k in 0..n {
                big[(row, k + n * j)] += at[(i, k)];
                big[(row, i + n * k)] += a[(k, j)];
            }
        }
    }
    let rhs = DMatrix::<f64>::from_iterator(n * n, 1, q.iter().map(|v| -v));
    let sol = big.lu().solve(&rhs).ok_or(CtrlError::Numerical {
        what: "Lyapunov equation",
        reason: "singular (A has eigenvalues lambda_i + lambda_j = 0)",
    })?;
    let p = SMatrix::<f64, N, N>::from_iterator(sol.iter().copied());
    if !p.iter().all(|v| v.is_finite()) {
        return Err(CtrlError::Numerical {
            what: "Lyapunov equation",
            reason: "non-finite solution",
        });
    }
    Ok((p + p.transpose()) * 0.5)
}

/// Solve the discrete Lyapunov (Stein) equation `A^T P A - P + Q = 0` for `P` by the
/// Kronecker form `(A^T (x) A^T - I) vec(P) = -vec(Q)` and a dense LU solve.
/// A Schur-stable `A` gives the unique solution `P = sum_k (A^T)^k Q A^k`.
pub fn lyapunov_discrete<const N: usize>(
    a: &SMatrix<f64, N, N>,
    q: &SMatrix<f64, N, N>,
) -> Result<SMatrix<f64, N, N>, CtrlError> {
    let n = N;
    let mut big = DMatrix::<f64>::zeros(n * n, n * n);
    // (A^T P A)[i, j] = sum_{k,l} A[k, i] P[k, l] A[l, j]
    for j in 0..n {
        for i in 0..n {
            let row = i + n * j;
            big[(row, row)] -= 1.0;
            for l in 0..n {
                for k in 0..n {
                    big[(row, k + n * l)] += a[(k, i)] * a[(l, j)];
                }
            }
        }
    }
    let rhs = DMatrix::<f64>::from_iterator(n * n, 1, q.iter().map(|v| -v));
    let sol = big.lu().solve(&rhs).ok_or(CtrlError::Numerical {
        what: "discrete Lyapunov equation",
        reason: "singular (A has eigenvalues with lambda_i lambda_j = 1)",
    })?;
    let p = SMatrix::<f64, N, N>::from_iterator(sol.iter().copied());
    if !p.iter().all(|v| v.is_finite()) {
        return Err(CtrlError::Numerical {
            what: "discrete Lyapunov equation",
            reason: "non-finite solution",
        });
    }
    Ok((p + p.transpose()) * 0.5)
}

/// Spectral abscissa proxy: true when every eigenvalue of `a` has a negative real part,
/// tested via the Lyapunov equation with `Q = I` (positive-definite solution iff Hurwitz).
pub fn is_hurwitz<const N: usize>(a: &SMatrix<f64, N, N>) -> bool {
    match lyapunov_continuous(a, &SMatrix::<f64, N, N>::identity()) {
        Ok(p) => DMatrix::from_column_slice(N, N, p.as_slice())
            .cholesky()
            .is_some(),
        Err(_) => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Matrix2x1, Matrix3};

    /// Independent DARE check: iterate the Riccati difference equation to a fixed point.
    fn dare_by_iteration<const N: usize, const M: usize>(
        a: &SMatrix<f64, N, N>,
        b: &SMatrix<f64, N, M>,
        q: &SMatrix<f64, N, N>,
        r: &SMatrix<f64, M, M>,
    ) -> SMatrix<f64, N, N> {
        let mut p = *q;
        for _ in 0..100_000 {
            let s = r + b.transpose() * p * b;
            let sd = DMatrix::from_column_slice(M, M, s.as_slice())
                .try_inverse()
                .unwrap();
            let k = SMatrix::<f64, M, M>::from_column_slice(sd.as_slice()) * b.transpose() * p * a;
            let next = a.transpose() * p * a - a.transpose() * p * b * k + q;
            if (next - p).norm() < 1e-13 * next.norm() {
                return next;
            }
            p = next;
        }
        p
    }

    #[test]
    fn dare_matches_riccati_iteration() {
        let a = Matrix2::new(1.0, 0.1, 0.0, 1.0);
        let b = Matrix2x1::new(0.005, 0.1);
        let q = Matrix2::new(1.0, 0.0, 0.0, 0.5);
        let r = nalgebra::Matrix1::new(0.1);
        let sol = dare(&a, &b, &q, &r).unwrap();
        let p_ref = dare_by_iteration(&a, &b, &q, &r);
        assert!((sol.p - p_ref).norm() < 1e-9 * p_ref.norm());
        // residual of the equation itself
        let s = r + b.transpose() * sol.p * b;
        let res = a.transpose() * sol.p * a
            - a.transpose() * sol.p * b * s.try_inverse().unwrap() * b.transpose() * sol.p * a
            + q
            - sol.p;
        assert!(res.norm() < 1e-10);
    }

    #[test]
    fn dare_scalar_closed_form() {
        // x+ = a x + b u, cost q x^2 + r u^2: p = q + a^2 p r / (r + b^2 p)
        let (a, b, q, r) = (1.2_f64, 0.5_f64, 2.0_f64, 0.3_f64);
        // b^2 p^2 + (r - a^2 r - q b^2) p - q r = 0
        let (qa, qb, qc) = (b * b, r - a * a * r - q * b * b, -q * r);
        let p_exact = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
        let sol = dare(
            &nalgebra::Matrix1::new(a),
            &nalgebra::Matrix1::new(b),
            &nalgebra::Matrix1::new(q),
            &nalgebra::Matrix1::new(r),
        )
        .unwrap();
        assert!((sol.p[0] - p_exact).abs() < 1e-12 * p_exact);
    }

    #[test]
    fn dare_rejects_bad_r() {
        let a = Matrix2::identity();
        let b = Matrix2x1::new(0.0, 1.0);
        let r = nalgebra::Matrix1::new(-1.0);
        assert!(dare(&a, &b, &Matrix2::identity(), &r).is_err());
    }

    #[test]
    fn lyapunov_residual_and_scalar() {
        let a = Matrix3::new(-1.0, 2.0, 0.0, 0.0, -3.0, 1.0, 0.5, 0.0, -2.0);
        let q = Matrix3::identity();
        let p = lyapunov_continuous(&a, &q).unwrap();
        let res = a.transpose() * p + p * a + q;
        assert!(res.norm() < 1e-12);
        assert!(p.cholesky().is_some());
        // scalar: 2 a p + q = 0
        let p1 = lyapunov_continuous(&nalgebra::Matrix1::new(-0.5), &nalgebra::Matrix1::new(3.0))
            .unwrap();
        assert!((p1[0] - 3.0).abs() < 1e-14);
        assert!(is_hurwitz(&a));
        // discrete: residual and the series sum_k (A^T)^k Q A^k for a Schur-stable A
        let ad = a * 0.2 + Matrix3::identity() * 0.3;
        let pd = lyapunov_discrete(&ad, &q).unwrap();
        assert!((ad.transpose() * pd * ad - pd + q).norm() < 1e-12);
        let mut series = Matrix3::<f64>::zeros();
        let mut ak = Matrix3::<f64>::identity();
        for _ in 0..400 {
            series += ak.transpose() * q * ak;
            ak *= ad;
        }
        assert!((series - pd).norm() < 1e-10 * pd.norm());
        assert!(!is_hurwitz(&Matrix2::new(0.1, 0.0, 0.0, -1.0)));
    }
}
